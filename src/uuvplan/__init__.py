"""uuvplan: hierarchical DE-based mission and motion planning for a UUV.

Implements MahmoudZadeh, Powers & Atyabi, "UUV's Hierarchical DE-based Motion
Planning in a Semi Dynamic Underwater Wireless Sensor Network": an environment
layer (coast, sensor network, Lamb-Oseen currents, obstacles), a base layer
(global route planner, orienteering by Differential Evolution), an inner layer
(current-aware B-spline local path planner by DE) and the re-planning mission
loop.  Frame: local metres, x east, y north, z depth positive down; time in
seconds since mission start.
"""

from __future__ import annotations

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
