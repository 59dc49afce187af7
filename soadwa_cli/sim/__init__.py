"""Simulation: the world (known map, unknown obstacles, pedestrians), the sensor and closed-loop episodes."""
