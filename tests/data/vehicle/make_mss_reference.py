"""Generate mss_remus100_run.json: one run of the MSS remus100 model (not part of the test suite).

Provenance: PythonVehicleSimulator (github.com/cybergalactic/PythonVehicleSimulator,
commit c717e073d7a839dcb5956cf20c595132f1fa249a, 2025-05-13), T. I. Fossen's Python port of
the MSS toolbox; its ``remus100`` class, stepped with its own ``dynamics`` (forward Euler) and
``attitudeEuler`` at 0.02 s from rest at the surface in still water.  Inputs (MSS signs: a
positive rudder turns to starboard, a positive stern plane pitches the nose down): 1,525 rpm
throughout; rudder +10 deg from 20 s to 40 s; stern planes -5 deg from 45 s.  Recorded every
second: t [s], x north, y east, z down [m], roll, pitch, yaw [rad], u, v, w [m/s], p, q, r [rad/s].

Run with the simulator's ``src`` folder on ``PYTHONPATH``::

    PYTHONPATH=/path/to/PythonVehicleSimulator/src python make_mss_reference.py
"""

import json
import math

import numpy as np
from python_vehicle_simulator.lib.gnc import attitudeEuler
from python_vehicle_simulator.vehicles.remus100 import remus100


def inputs(t):
    rudder = math.radians(10.0) if 20.0 <= t < 40.0 else 0.0
    stern = math.radians(-5.0) if t >= 45.0 else 0.0
    return np.array([rudder, stern, 1525.0])


def main():
    vehicle = remus100()
    dt = 0.02
    eta = np.zeros(6)
    nu = np.zeros(6)
    u_actual = np.zeros(3)
    rows = []
    for i in range(3001):
        t = i * dt
        if i % 50 == 0:
            rows.append([round(t, 6), *eta.tolist(), *nu.tolist()])
        nu, u_actual = vehicle.dynamics(eta, nu, u_actual, inputs(t), dt)
        eta = attitudeEuler(eta, nu, dt)
    out = {
        "provenance": __doc__.split("\n\n")[1].replace("\n", " "),
        "columns": ["t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"],
        "rows": rows,
    }
    with open("mss_remus100_run.json", "w") as f:
        json.dump(out, f, indent=0)


if __name__ == "__main__":
    main()
