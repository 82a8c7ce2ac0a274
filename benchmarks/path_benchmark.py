"""Local path planner benchmark: ``de`` vs analytic optima and vs the ``graph`` reference.

Run ``python benchmarks/path_benchmark.py [--seed N] [--quick]``.  It prints three tables.

1. Analytic cases of ``data/zermelo.md``, scaled to metres: distances x 1 km,
   ``V = 2.82 m/s``, currents x 2.82 m/s, shear rates x 2.82e-3 1/s; no
   kinematic limits (Zermelo's problem has none).  Target: ``de`` within 1 %.
   The optima are recomputed in closed form by
   :mod:`uuvplan.path.testflows`, so ``--data`` is not needed.
   DE is not seeded with the straight line (the uniform-current optimum).
2. Vortex legs (2-5 km, seeded): single Lamb-Oseen vortex across the leg,
   counter-rotating pairs, five random vortices, and the same with an island
   or a peninsula in the way; peak speeds around the 0.5 m/s sway limit, so
   the limits bind.  The paper's limits apply, and the ``graph`` reference
   keeps them as hard constraints (``GraphParams(hard_limits=True)``).
   Columns: straight line time (``*`` when infeasible), reference, ``de``,
   ratio ``de / graph``, collision-free and feasibility flags.  Targets where
   both are feasible: median ratio <= 1.02, worst <= 1.05.
3. ``de`` planning time per 3 km leg (median over the set of the process
   CPU time, scaled by ``3 km / D``) and cost evaluations per CPU second.  On
   a shared machine these numbers are still noisy.
4. Mission legs: whole default-scenario missions (real Whitsunday coast,
   time-varying vortex field, uncertain static and moving obstacles, the
   paper's limits) for several seeds.  Every local plan and refinement the
   mission asks for is recorded: its straight-line time, the ``de`` time,
   feasibility, evaluations and CPU time (``time.thread_time`` of the
   planning thread, so the mission's concurrent route planning is not
   counted); then the median CPU per 3 km leg and the mission's own outcome
   and wall time.  ``--mission-seeds`` picks the seeds (``""`` skips it).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from uuvplan.env.currents import CurrentSum, LambOseenVortex, UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.path import DEPathParams, GraphParams, LegProblem, plan_path
from uuvplan.path.evaluate import evaluate_path
from uuvplan.path.testflows import LinearShearCurrent, shear_time, uniform_time

V = 2.82
KM = 1000.0


#: Analytic cases: DE is not handed the straight line (the optimum in a uniform current).
UNSEEDED = DEPathParams(straight_seed=False)
#: The reference of section 2 keeps the mission's limits as hard constraints.
HARD_GRAPH = GraphParams(hard_limits=True, smooth=False)  # the lattice optimum as the reference
RAW_GRAPH = GraphParams(smooth=False)


def analytic_rows(rng: np.random.Generator) -> list[tuple[str, float, float, float]]:
    rows = []
    uniform = [((0, 0), (0, 1), (0.5, 0)), ((0, 0), (1, 0), (0.5, 0)), ((0, 0), (-1, 0), (0.5, 0)),
               ((0, 0), (3, 4), (0.3, -0.2))]
    for a, b, w in uniform:
        u, v = w[0] * V, w[1] * V
        start, goal = [a[0] * KM, a[1] * KM, 0.0], [b[0] * KM, b[1] * KM, 0.0]
        p = LegProblem(start, goal, speed=V, current=UniformCurrent(u, v), limits=None)
        ref = uniform_time(start, goal, u, v, V)
        de = plan_path(p, "de", rng, UNSEEDED)
        g = plan_path(p, "graph", params=RAW_GRAPH)
        rows.append((f"uniform {a}->{b} w={w}", ref, de.time, g.time))
    shear = [((0, 0), (4, 1), 0.5), ((0, 0), (0, 2), 0.4), ((0, 1), (-3, 1), 0.3)]
    for a, b, rate in shear:
        start, goal = [a[0] * KM, a[1] * KM, 0.0], [b[0] * KM, b[1] * KM, 0.0]
        s = rate * V / KM
        p = LegProblem(start, goal, speed=V, current=LinearShearCurrent(s), limits=None)
        ref = shear_time(start, goal, s, V)
        de = plan_path(p, "de", rng, UNSEEDED)
        g = plan_path(p, "graph", params=RAW_GRAPH)
        rows.append((f"shear {a}->{b} a={rate}", ref, de.time, g.time))
    return rows


def vortex(x: float, y: float, radius: float, peak: float) -> LambOseenVortex:
    """A vortex of core radius [m] whose peak tangential speed is ``peak`` [m/s] (sign = sense)."""
    return LambOseenVortex(x, y, radius, peak * radius / 0.10186)


def polygon_circle(cx: float, cy: float, r: float, n: int = 24) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def make_leg(kind: str, rng: np.random.Generator) -> tuple[str, LegProblem]:
    d = rng.uniform(2.0, 5.0) * KM
    ang = rng.uniform(0, 2 * np.pi)
    start = np.array([0.0, 0.0, 0.0])
    goal = np.array([d * np.cos(ang), d * np.sin(ang), 0.0])
    ea = goal[:2] / d
    ec = np.array([-ea[1], ea[0]])

    def at(a: float, c: float) -> np.ndarray:
        return a * ea + c * ec

    fields = []
    polys = []
    if kind in ("single", "single+island"):
        c = at(rng.uniform(0.35, 0.65) * d, rng.uniform(-0.15, 0.15) * d)
        fields.append(vortex(*c, rng.uniform(300, 700), rng.choice([-1, 1]) * rng.uniform(0.3, 0.6)))
    if kind == "pair":
        a0 = rng.uniform(0.35, 0.65) * d
        sep = rng.uniform(500, 900)
        r = rng.uniform(300, 500)
        peak = rng.uniform(0.25, 0.5)
        sense = rng.choice([-1, 1])
        fields.append(vortex(*at(a0, sep / 2), r, sense * peak))
        fields.append(vortex(*at(a0, -sep / 2), r, -sense * peak))
    if kind in ("random5", "random5+peninsula"):
        for _ in range(5):
            c = at(rng.uniform(0.0, 1.0) * d, rng.uniform(-0.4, 0.4) * d)
            fields.append(vortex(*c, rng.uniform(250, 700), rng.choice([-1, 1]) * rng.uniform(0.15, 0.4)))
    if kind == "single+island":
        polys.append(polygon_circle(*at(rng.uniform(0.3, 0.7) * d, rng.uniform(-100, 100)), rng.uniform(200, 400)))
    if kind == "random5+peninsula":
        a0 = rng.uniform(0.35, 0.65) * d
        side = rng.choice([-1, 1])
        w = rng.uniform(150, 300)
        far = side * (d + 2000.0)
        tip = side * -rng.uniform(0.1, 0.25) * d
        polys.append(np.array([at(a0 - w, far), at(a0 + w, far), at(a0 + w, tip), at(a0 - w, tip)]))
    margin = 0.6 * d + 500.0
    lo = np.minimum(start[:2], goal[:2]) - margin
    hi = np.maximum(start[:2], goal[:2]) + margin
    bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    land = None
    if polys:
        cell = 10.0
        shape = (math.ceil((hi[1] - lo[1]) / cell), math.ceil((hi[0] - lo[0]) / cell))
        land = LandMask.from_polygons(polys, bounds, shape)
    current = fields[0] if len(fields) == 1 else CurrentSum(tuple(fields))
    return f"{kind} D={d / KM:.1f}km", LegProblem(start, goal, speed=V, current=current, land=land, bounds=bounds)


def straight(p: LegProblem):  # type: ignore[no-untyped-def]
    f = np.linspace(0, 1, max(50, int(p.distance / 10)))[:, None]
    return evaluate_path(p, p.start + f * (p.goal - p.start), method="line")


def collision_free(r) -> bool:  # type: ignore[no-untyped-def]
    return r.penalties.get("land", 0) == 0 and r.penalties.get("obstacle", 0) == 0 and math.isfinite(r.time)


def mission_legs(seeds: list[int]) -> None:
    """Section 4: run default-scenario missions and report every local plan they request."""
    import uuvplan.mission.inner_layer as inner
    import uuvplan.mission.safety as safety
    from uuvplan.mission import Mission, options_from_scenario
    from uuvplan.scenario import default_scenario

    records: list[dict] = []
    # The inner layer plans and refines; the safety fallbacks plan again (fresh plan, graph reference).
    real_plan, real_refine = inner.plan_path, inner.refine_path

    def timed(kind, fn, problem, *args, **kwargs):  # type: ignore[no-untyped-def]
        c0 = time.thread_time()
        try:
            res = fn(*args, **kwargs)
        except Exception:
            records.append({"kind": kind, "problem": problem, "result": None, "cpu": time.thread_time() - c0})
            raise
        cpu = time.thread_time() - c0
        records.append({"kind": kind, "problem": problem, "result": res, "cpu": cpu})
        return res

    def plan(problem, *a, **k):  # type: ignore[no-untyped-def]
        method = k.get("method", a[0] if a else "de")
        return timed("plan" if method == "de" else method, real_plan, problem, problem, *a, **k)

    inner.plan_path = safety.plan_path = plan
    inner.refine_path = lambda prev, problem, *a, **k: timed("refine", real_refine, problem, prev, problem, *a, **k)
    print("== 4. mission legs (default scenario: coast, time-varying vortex field, obstacles, paper limits) ==")
    print(f"{'seed':>4s} {'#':>3s} {'kind':6s} {'D km':>5s} {'t0 s':>7s} {'line':>9s} {'planned':>9s} {'gain%':>6s} "
          f"{'feas':>4s} {'max sway':>8s} {'cpu s':>6s} {'evals':>6s}")
    per3km, cpu_all, summaries = [], [], []
    try:
        for seed in seeds:
            records.clear()
            scen = default_scenario()
            w0 = time.perf_counter()
            c0 = time.process_time()
            result = Mission(scen, seed, options=options_from_scenario(scen)).run()
            wall, proc = time.perf_counter() - w0, time.process_time() - c0
            plan_cpu = sum(r["cpu"] for r in records)
            for i, r in enumerate(records):
                p, res = r["problem"], r["result"]
                if res is None:
                    print(f"{seed:4d} {i:3d} {r['kind']:6s} {p.distance / KM:5.2f} {p.t0:7.0f} "
                          f"{'(failed: no route)':>36s} {r['cpu']:6.3f}")
                    cpu_all.append(r["cpu"])
                    continue
                line = straight(p)
                lt = f"{line.time:.1f}" + ("" if line.feasible else "*")
                gain = 100.0 * (1.0 - res.time / line.time) if math.isfinite(line.time) else float("nan")
                sway = float(np.max(np.abs(res.kinematics["sway"]))) if len(res.kinematics.get("sway", [])) else 0.0
                d = max(p.distance, 1.0)
                print(f"{seed:4d} {i:3d} {r['kind']:6s} {d / KM:5.2f} {p.t0:7.0f} {lt:>9s} {res.time:9.1f} "
                      f"{gain:6.1f} {'yn'[not res.feasible]:>4s} {sway:8.3f} {r['cpu']:6.3f} {res.n_evaluations:6d}")
                cpu_all.append(r["cpu"])
                if r["kind"] == "plan" and d > 300.0:  # de plans (not refinements, not graph)
                    per3km.append(r["cpu"] * 3000.0 / d)
            summaries.append(f"seed {seed}: {'SUCCESS' if result.success else 'FAILED'}, "
                             f"{len(records)} local plans, planning CPU {plan_cpu:.2f} s, "
                             f"mission wall {wall:.2f} s (process CPU {proc:.2f} s)")
    finally:
        inner.plan_path = safety.plan_path = real_plan
        inner.refine_path = real_refine
    print("(* straight line infeasible; gain = straight-line time saved; kind: plan = de, refine = de warm-started,"
          " graph = the mission's fallback for a plan that is not collision-free; cpu = thread CPU of one call)")
    for line_ in summaries:
        print(line_)
    if per3km:
        print(f"median de CPU per 3 km leg (plans, D > 300 m): {statistics.median(per3km):.3f} s "
              f"(target <= 0.2 s); median CPU per local plan: {statistics.median(cpu_all):.3f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--quick", action="store_true", help="fewer legs (10 instead of 20)")
    ap.add_argument("--data", default="../shared/data", help="unused: the analytic optima are recomputed")
    ap.add_argument("--mission-seeds", default="1,2,3",
                    help="comma-separated mission seeds for section 4 (empty: skip)")
    ap.add_argument("--only-missions", action="store_true", help="run section 4 only")
    args = ap.parse_args()
    seeds = [int(v) for v in args.mission_seeds.split(",") if v.strip()]
    if args.only_missions:
        mission_legs(seeds)
        return
    # Independent streams: the legs do not change when the planners draw more or fewer numbers.
    leg_seq, plan_seq = np.random.SeedSequence(args.seed).spawn(2)
    leg_rng = np.random.default_rng(leg_seq)
    rng = np.random.default_rng(plan_seq)

    print("== 1. analytic optima (zermelo.md, scaled: km, V = 2.82 m/s, no limits) ==")
    print(f"{'case':40s} {'T*':>9s} {'de':>9s} {'err%':>7s} {'graph':>9s} {'err%':>7s}")
    for name, ref, de, g in analytic_rows(rng):
        print(f"{name:40s} {ref:9.2f} {de:9.2f} {100 * (de / ref - 1):7.3f} {g:9.2f} {100 * (g / ref - 1):7.3f}")

    kinds = ["single", "pair", "random5", "single+island", "random5+peninsula"]
    per_kind = 2 if args.quick else 4
    print()
    print("== 2. vortex legs (paper limits: surge 2.7, |sway| 0.5 m/s, |yaw rate| 17 deg/s; "
          "reference: graph with the limits as hard constraints) ==")
    print(f"{'leg':28s} {'line':>9s} {'graph':>9s} {'de':>9s} {'de/graph':>8s} {'coll.free':>9s} "
          f"{'feasible':>8s} {'de cpu s':>8s} {'evals':>6s}")
    ratios, per3km, eps, ratios_ref_ok = [], [], [], []
    n_de_feasible = n_graph_feasible = n_legs = 0
    all_free = True
    for kind in kinds:
        for _ in range(per_kind):
            name, p = make_leg(kind, leg_rng)
            n_legs += 1
            line = straight(p)
            try:
                g = plan_path(p, "graph", params=HARD_GRAPH)
            except Exception:  # no lattice route within the limits
                g = None
            c0 = time.process_time()
            de = plan_path(p, "de", rng)
            cpu = time.process_time() - c0
            if g is None:
                print(f"{name:28s} {'':>9s} {'none':>9s} {de.time:9.1f} {'':>8s} {'-/' + 'yn'[not collision_free(de)]:>9s} "
                      f"{'-/' + 'yn'[not de.feasible]:>8s} {cpu:8.3f} {de.n_evaluations:6d}")
                n_de_feasible += de.feasible
                continue
            ratio = de.time / g.time
            ratios.append(ratio)
            n_de_feasible += de.feasible
            n_graph_feasible += g.feasible
            if g.feasible and de.feasible:
                ratios_ref_ok.append(ratio)
            per3km.append(cpu * 3000.0 / p.distance)
            eps.append(de.n_evaluations / cpu)
            free = collision_free(g) and collision_free(de)
            all_free &= free
            lt = f"{line.time:.1f}" + ("" if line.feasible else "*")
            flags = f"{'yn'[not collision_free(g)]}/{'yn'[not collision_free(de)]}"
            feas = f"{'yn'[not g.feasible]}/{'yn'[not de.feasible]}"
            print(f"{name:28s} {lt:>9s} {g.time:9.1f} {de.time:9.1f} {ratio:8.4f} {flags:>9s} "
                  f"{feas:>8s} {cpu:8.3f} {de.n_evaluations:6d}")
    print("(* straight line infeasible: land, obstacle or a kinematic limit; flags graph/de; "
          "cpu = process time of one de run)")
    print(f"feasible (within every limit): de {n_de_feasible}/{n_legs}, graph reference {n_graph_feasible}/{n_legs}")
    if ratios:
        print(f"de/graph over all legs with a reference: median {statistics.median(ratios):.4f}, "
              f"worst {max(ratios):.4f}; all collision-free: {all_free}")
    if ratios_ref_ok:
        print(f"de/graph where both are feasible ({len(ratios_ref_ok)} legs): "
              f"median {statistics.median(ratios_ref_ok):.4f} (target <= 1.02), worst {max(ratios_ref_ok):.4f} "
              "(target <= 1.05)")
    print()
    print("== 3. de planning speed (shared machine: noisy) ==")
    print(f"median planning CPU time per 3 km leg: {statistics.median(per3km):.3f} s "
          "(target <= 0.2 s, one core)")
    print(f"median cost evaluations per CPU second: {statistics.median(eps):,.0f} paths/s")
    if seeds:
        print()
        mission_legs(seeds)


if __name__ == "__main__":
    main()
