"""Grids: the occupancy-grid type, its file formats, random maps, exact geometry and distance fields."""
