"""Compiled trial generation of the paper strategy (numba, ``cache=True``).

:func:`paper_trials` builds a whole generation's trial vectors from the random
numbers :class:`~uuvplan.optim.de.DifferentialEvolution` draws (in the same
order, from the same generator, as the numpy version): the donor of eq. (18),
the mutation of eq. (17), the binomial crossover of eq. (19) with one forced
index for the population, and the bounds.  Same formulas, same order of the
floating-point operations, so the same trials bit for bit (tests compare the
two); one compiled call instead of some thirty small numpy operations per
generation.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Bounds modes of :func:`paper_trials` (``"random"`` stays in numpy: it draws more numbers).
BOUNDARY_CODES = {"none": 0, "clip": 1, "reflect": 2}


@numba.njit(cache=True, nogil=True)
def paper_trials(
    pop: FloatArray,
    partners: NDArray[np.intp],
    lam: FloatArray,
    scale: float,
    u: FloatArray,
    crossover: float,
    forced: int,
    lo: FloatArray,
    hi: FloatArray,
    boundary: int,
    out: FloatArray,
) -> None:
    """Trials ``out (P, D)`` of population ``pop (P, D)`` by eq. (17)-(19).

    ``partners (P, >= 3)`` are the rows ``r1, r2, r3`` of every target,
    ``lam (P, 3)`` the donor's raw weights ``U(0, 1)``, ``u (P, D)`` the
    crossover draws, ``forced`` the crossover index shared by the population,
    ``boundary`` a :data:`BOUNDARY_CODES` value.
    """
    npop, dim = pop.shape
    any_out = False
    for p in range(npop):
        r0 = partners[p, 0]
        r1 = partners[p, 1]
        r2 = partners[p, 2]
        l0 = lam[p, 0] + 1e-12
        l1 = lam[p, 1] + 1e-12
        l2 = lam[p, 2] + 1e-12
        total = l0 + l1 + l2
        l0 /= total
        l1 /= total
        l2 /= total
        for d in range(dim):
            if u[p, d] <= crossover or d == forced:
                donor = 0.0 + l0 * pop[r0, d]
                donor = donor + l1 * pop[r1, d]
                donor = donor + l2 * pop[r2, d]
                v = donor + scale * (pop[r0, d] - pop[r1, d])
            else:
                v = pop[p, d]
            if v < lo[d] or v > hi[d]:
                any_out = True
            out[p, d] = v
    if boundary == 0 or not any_out:
        return
    for p in range(npop):
        for d in range(dim):
            v = out[p, d]
            if boundary == 1:
                out[p, d] = min(max(v, lo[d]), hi[d])
                continue
            # reflect (as numpy: once any component is out, every one is folded)
            width = hi[d] - lo[d]
            safe = width if width > 0.0 else 1.0
            m = (v - lo[d]) % (2.0 * safe)
            if m > safe:
                m = 2.0 * safe - m
            out[p, d] = lo[d] + m if width > 0.0 else lo[d]
