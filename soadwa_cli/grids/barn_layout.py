"""The layout of the BARN worlds, as the bundled grids lay them out (the benchmark's protocol and
score: :mod:`soadwa_cli.benchmarks.barn`; the reader of the bundled worlds:
:mod:`soadwa_cli.grids.formats.barn`).

Layout (Gazebo metres; one lattice of 0.15 m cells, cylinder centres on the cell centres):

* the field: 30 x 30 cells of unit cylinders (radius 0.075 m), centres x = -4.425 + 0.15 i
  (i = 0..29), y = 0.075 + 0.15 (34 + j) (j = 0..29), i.e. y 5.175 .. 9.525;
* the start area below it (lattice rows 0..33): side walls on field columns 0 and 29 and a back
  wall on row 0 (y = 0.075), so the robot can only leave through the field;
* open space past the field up to beyond the goal, and :data:`MARGIN_COLS` free columns each side.

The bundled grid of world N (:func:`soadwa_cli.grids.formats.barn.barn_grid`) has its cell (0, 0)
centred at :data:`ORIGIN`, so map-frame metres are Gazebo metres.
"""

from __future__ import annotations

import numpy as np

RESOLUTION = 0.15  # m per cell: the cylinder spacing
CYLINDER_RADIUS = 0.075
N_WORLDS = 300
FIELD_COLS = FIELD_ROWS = 30
FIELD_ROW0 = 34  # lattice row of field row 0 (rows 0..33: the start area)
START_AREA_ROWS = FIELD_ROW0  # lattice rows 0..33
FIELD_X0 = -4.425  # Gazebo x of field column 0
LATTICE_Y0 = 0.075  # Gazebo y of lattice row 0 (the back wall)
MARGIN_COLS = 10  # free columns beside the field and the start area (1.5 m of open space)
TOP_ROW = 96  # last lattice row: y = 14.475 m, 1.475 m past the goal
MAP_WIDTH = FIELD_COLS + 2 * MARGIN_COLS
MAP_HEIGHT = TOP_ROW + 1
ORIGIN = (FIELD_X0 - MARGIN_COLS * RESOLUTION, LATTICE_Y0)  # centre of map cell (0, 0), Gazebo metres


def field_cell_to_map(i, j):
    """Map cell (x, y) of field cell (i, j) (column, row; also the A* path files' (x, y))."""
    return np.asarray(i) + MARGIN_COLS, np.asarray(j) + FIELD_ROW0


def start_area_walls() -> np.ndarray:
    """bool [y, x] of the map: the start area's side walls and back wall (the world writer's
    containment walls: field columns 0 and 29 on lattice rows 0..33, and row 0 across)."""
    walls = np.zeros((MAP_HEIGHT, MAP_WIDTH), dtype=bool)
    left, right = MARGIN_COLS, MARGIN_COLS + FIELD_COLS - 1
    walls[0:START_AREA_ROWS, left] = True
    walls[0:START_AREA_ROWS, right] = True
    walls[0, left:right + 1] = True
    return walls
