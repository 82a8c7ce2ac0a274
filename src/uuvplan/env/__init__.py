"""The environment layer: coast and land mask, sensor network, ocean currents, obstacles,
bathymetry, and the world (the truth) with its snapshots (what the vehicle knows)."""
