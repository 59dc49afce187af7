# The scenario library: configs list these by name under `scenarios:` (a scenario written out in a
# config works too). Cells are (x, y) with y up; pedestrian points are metres (cell centres are
# whole numbers). Unknown obstacle rectangles are [x0, y0, x1, y1] cells, inclusive; they sit on or
# next to the improved A* path so that the robot must really go round them or squeeze past.
# Pedestrians are synced: each reaches the middle of its walk when a robot driving the global
# path at guidance.sync_speed would pass it, so the walks really cross the robot's way.
#
# scenario1's obstacles and pedestrians were placed by hand on the global path (blocks in 2-cell
# doors or against other blocks were moved out: they made dead ends no non-replanning DWA
# escapes). scenario2's were placed by the rule of tools/author_scenario2.py (--placements), on the
# article profile's improved A* path, before any closed-loop result on that map was seen.
# scenario2_rooms (s2r_*) is the earlier room-and-door map, kept for the local-minimum experiment.

s1_static_known:
  kind: static_known
  map: {file: scenario1}

s2_static_known:
  kind: static_known
  map: {file: scenario2}

s1_static_unknown:
  kind: static_unknown
  map: {file: scenario1}
  unknown_obstacles: &s1_unknown
    - [2, 1, 3, 2]      # on the first leg, in the start yard
    - [17, 16, 18, 17]  # on the long diagonal across the plaza
    - [27, 25, 27, 26]  # squeezes the goal strip to two cells

s2_static_unknown:
  kind: static_unknown
  map: {file: scenario2}
  unknown_obstacles: &s2_unknown
    - [11, 10, 12, 11]  # on the global path at a third of its length (see the placement rule)
    - [18, 23, 19, 23]  # on it past two thirds, the first isolated spot

s1_dynamic_unknown:
  kind: dynamic_unknown
  map: {file: scenario1}
  pedestrians: &s1_pedestrians
    - {a: [6.0, 1.0], b: [2.0, 5.0], speed: 0.6}     # crosses the first leg
    - {a: [19.5, 12.5], b: [14.5, 17.5], speed: 0.8} # crosses the plaza diagonal
    - {a: [22.5, 24.5], b: [22.5, 20.5], speed: 0.5, mode: once}  # steps out of the gap near the goal

s2_dynamic_unknown:
  kind: dynamic_unknown
  map: {file: scenario2}
  pedestrians: &s2_pedestrians
    - {a: [9.72, 7.96], b: [9.22, 11.93], speed: 0.7}  # across the path at 30 % of its length
    - {a: [22.54, 27.08], b: [22.27, 29.06], speed: 0.5, mode: once}  # across it at 60 %

# Figure 15: both maps with the unknown obstacles AND the pedestrians above.
s1_comparison:
  kind: dynamic_unknown
  map: {file: scenario1}
  unknown_obstacles: *s1_unknown
  pedestrians: *s1_pedestrians

s2_comparison:
  kind: dynamic_unknown
  map: {file: scenario2}
  unknown_obstacles: *s2_unknown
  pedestrians: *s2_pedestrians

# Table 6 stand-in for the article's real-robot test: a 50 x 36 m lab (rooms off one corridor),
# from a bench in the bottom-left room to a desk in the top-right room (~60 m).
lab:
  kind: dynamic_unknown
  map: {file: lab}
  start: [5, 4]
  goal: [44, 31]
  unknown_obstacles:
    - [9, 11, 9, 12]    # a trolley beside the way out of the first room
    - [20, 16, 21, 16]  # boxes on the corridor floor
    - [31, 18, 32, 18]  # and on its other side further on
  pedestrians:
    - {a: [34.0, 17.0], b: [14.0, 17.0], speed: 0.5}  # walks the corridor towards the robot
    - {a: [47.5, 21.5], b: [41.0, 21.5], speed: 0.5, mode: once}  # crosses the last room

# Beyond the article: the room-and-door map, on which goal-only DWA meets local minima (wall
# pockets facing the goal) that key-point guidance avoids. Its obstacles and pedestrians are the
# ones placed by hand for it before it was replaced as scenario2.
s2r_static_known:
  kind: static_known
  map: {file: scenario2_rooms}

s2r_dynamic_unknown:
  kind: dynamic_unknown
  map: {file: scenario2_rooms}
  unknown_obstacles:
    - [19, 23, 20, 24]  # on the diagonal to the door of the goal room, against its wall
    - [22, 27, 22, 28]  # just past that door, on the way up to the goal
  pedestrians:
    - {a: [15.0, 19.8], b: [19.5, 15.5], speed: 0.7}  # crosses the centre room diagonally
    - {a: [23.0, 22.5], b: [23.0, 28.5], speed: 0.5, mode: once}  # walks up beside the goal-room door
