"""Map-frame coordinates (issue 14 item 1): `--frame map` on plan and simulate, and the scenario key
`frame: map`, read start and goal as metres in the map's frame (the ROS origin of a ROS map, else
the centre of cell (0, 0)); the cell the point falls in is used, a point off the map is refused;
`--json` gives both frames."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from cli_in_process import main_in_process
from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats import load_map, save_map
from soadwa_cli.grids.grid import GridMap

RES = 0.1
ROS_CORNER = (-3.0, 2.0)  # nav2's origin: the lower-left corner of the map
# points inside cells (5, 5) and (35, 5), away from their edges (edges at -3 + k 0.1 and 2 + k 0.1)
START_M, GOAL_M = (-2.47, 2.53), (0.56, 2.58)
START_CELL, GOAL_CELL = (5, 5), (35, 5)


@pytest.fixture(scope="module")
def ros_map(tmp_path_factory):
    """A ROS map (yaml + pgm, written by save_map) of 40 x 20 cells of 0.1 m with its corner at
    (-3, 2): a wall across x cells 18-19 with a gap at the top, so a path must bend."""
    occ = np.zeros((20, 40), bool)
    occ[0:14, 18:20] = True
    folder = tmp_path_factory.mktemp("ros")
    grid = GridMap(occ, RES, (ROS_CORNER[0] + RES / 2, ROS_CORNER[1] + RES / 2))
    save_map(grid, folder / "room.yaml")
    back = load_map(folder / "room.yaml")
    assert back.origin == pytest.approx((-2.95, 2.05)) and back.resolution == pytest.approx(RES)
    return folder / "room.yaml"


def _plan(args: list[str]) -> tuple[int, dict | None, str]:
    rc, out, err = main_in_process(["plan", *args, "--robot-radius", "0.1", "--json"])
    return rc, (json.loads(out) if out else None), err


def test_plan_in_the_map_frame_of_a_ros_map(ros_map):
    rc, data, err = _plan(["--map", str(ros_map), "--frame", "map", "--start", "%g,%g" % START_M,
                           "--goal", "%g,%g" % GOAL_M])
    assert rc == 0, err
    assert data["status"] == "found" and data["frame"] == "map"
    assert data["start"] == list(START_CELL) and data["goal"] == list(GOAL_CELL)  # the existing keys: cells
    assert data["start_cell"] == list(START_CELL) and data["goal_cell"] == list(GOAL_CELL)
    # the cells' centres: corner + (cell + 1/2) resolution
    assert data["start_m"] == pytest.approx([-3.0 + 5.5 * RES, 2.0 + 5.5 * RES], abs=1e-9)
    assert data["goal_m"] == pytest.approx([-3.0 + 35.5 * RES, 2.0 + 5.5 * RES], abs=1e-9)
    path, cells = np.array(data["path"]), np.array(data["path_cells"])
    assert path.shape == cells.shape and path.shape[1] == 2
    assert path[0] == pytest.approx(data["start_m"], abs=1e-6) and path[-1] == pytest.approx(data["goal_m"], abs=1e-6)
    assert cells[0] == pytest.approx(START_CELL, abs=1e-5) and cells[-1] == pytest.approx(GOAL_CELL, abs=1e-5)
    assert np.allclose(cells, (path - np.array([-2.95, 2.05])) / RES, atol=1e-4)
    assert path[:, 1].max() > 2.0 + 14 * RES  # through the gap at the top of the wall
    # the same plan as one given in cells
    rc, cell_data, err = _plan(["--map", str(ros_map), "--start", "5,5", "--goal", "35,5"])
    assert rc == 0, err
    assert cell_data["frame"] == "cells" and cell_data["path"] == data["path"]
    assert cell_data["start_m"] == data["start_m"] and cell_data["path_cells"] == data["path_cells"]


@pytest.mark.parametrize("option, point", [("--start", "1.02,2.5"), ("--goal", "-1,1.99"), ("--start", "-3.01,3")])
def test_a_point_off_the_map_is_refused_with_one_line(ros_map, option, point):
    ends = {"--start": "%g,%g" % START_M, "--goal": "%g,%g" % GOAL_M, option: point}
    rc, data, err = _plan(["--map", str(ros_map), "--frame", "map", "--start", ends["--start"], "--goal",
                           ends["--goal"]])
    assert rc == 2 and data is None
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "room.yaml" in lines[0] and f"{option}: point (" in lines[0] and "off the map" in lines[0], lines[0]
    assert "x -3 .. 1 m, y 2 .. 4 m" in lines[0], lines[0]


def test_bad_frame_and_bad_points_are_refused(ros_map):
    for args, needle in ((["--frame", "world", "--start", "5,5", "--goal", "35,5"], "--frame"),
                         (["--frame", "map", "--start", "a,b", "--goal", "0.5,2.5"], "--start"),
                         (["--frame", "map", "--start", "nan,2.5", "--goal", "0.5,2.5"], "--start")):
        rc, data, err = _plan(["--map", str(ros_map), *args])
        assert rc == 2 and data is None and needle in err and len(err.strip().splitlines()) == 1, (args, err)


def test_the_default_frame_of_other_maps_is_cell_0_0_s_centre(tmp_path):
    (tmp_path / "open.txt").write_text("....\n.#..\n....\n")  # 4 x 3 cells of 1 m; the top line is y = 2
    rc, data, err = _plan(["--map", str(tmp_path / "open.txt"), "--frame", "map", "--start=-0.4,0.45",
                           "--goal", "3.3,1.6"])
    assert rc == 0, err
    assert data["start_cell"] == [0, 0] and data["goal_cell"] == [3, 2]
    assert data["start_m"] == [0.0, 0.0] and data["goal_m"] == [3.0, 2.0]
    rc, _, err = _plan(["--map", str(tmp_path / "open.txt"), "--frame", "map", "--start=-0.6,0", "--goal", "3,2"])
    assert rc == 2 and "--start: point (-0.6, 0) m is off the map (x -0.5 .. 3.5 m, y -0.5 .. 2.5 m" in err, err


def test_simulate_in_the_map_frame(ros_map):
    """simulate --map --frame map starts from the cell of the point; its JSON has both frames (a
    one-second episode: a timeout, exit status 1)."""
    rc, out, err = main_in_process(["simulate", "--map", str(ros_map), "--frame", "map", "--start",
                                    "%g,%g" % START_M, "--goal", "%g,%g" % GOAL_M, "--robot-radius", "0.1",
                                    "--set", "simulation.max_time_s=1", "--json"])
    assert rc == 1, err
    data = json.loads(out)
    assert data["outcome"] == "timeout" and data["frame"] == "map"
    assert data["start"] == list(START_CELL) and data["start_cell"] == list(START_CELL)
    assert data["goal_cell"] == list(GOAL_CELL)
    assert data["start_m"] == pytest.approx([-2.45, 2.55], abs=1e-9)
    assert data["trajectory"][0][:2] == pytest.approx(data["start_m"], abs=1e-3)
    rc, _, err = main_in_process(["simulate", "table5_soa_dwa", "--frame", "map"])
    assert rc == 2 and "--frame: goes with --map" in err, err


# ----------------------------------------------------------------------------- the scenario key

CONFIG = textwrap.dedent("""\
    name: framed
    trials: 1
    algorithms: [astar]
    robot: {radius_m: 0.1}
    scenarios:
      - name: room
        map: {file: room.yaml}
        FRAME
        start: START
        goal: GOAL
    """)


def _config(folder, frame: str, start, goal) -> str:
    return (CONFIG.replace("FRAME", frame).replace("START", json.dumps(list(start)))
            .replace("GOAL", json.dumps(list(goal))))


def test_scenario_key_frame_map(ros_map, tmp_path):
    """`frame: map` beside start/goal: the config's scenario holds the cells the points fall in,
    so its run is the same as the config given in cells; bad values are refused naming the key."""
    from soadwa_cli.experiments.config import load_config

    folder = ros_map.parent
    (folder / "in_m.yaml").write_text(_config(folder, "frame: map", START_M, GOAL_M))
    (folder / "in_cells.yaml").write_text(_config(folder, "frame: cells", START_CELL, GOAL_CELL))
    in_m, in_cells = load_config(folder / "in_m.yaml"), load_config(folder / "in_cells.yaml")
    assert in_m.scenarios[0].start == START_CELL and in_m.scenarios[0].goal == GOAL_CELL
    assert in_m.scenarios == in_cells.scenarios
    run_m, _ = api.run_config(folder / "in_m.yaml", workers=1, out=tmp_path / "m")
    run_c, _ = api.run_config(folder / "in_cells.yaml", workers=1, out=tmp_path / "c")
    cols = ["start_x", "start_y", "goal_x", "goal_y", "outcome", "path_length_m", "turning_points"]
    assert run_m.trials[cols].equals(run_c.trials[cols])
    assert bool(run_m.trials["success"].iloc[0])

    bad = {"off": (_config(folder, "frame: map", START_M, (1.5, 2.5)), ["scenarios[0].goal", "off the map"]),
           "word": (_config(folder, "frame: metres", START_M, GOAL_M), ["scenarios[0].frame", "cells, map"]),
           "text": (_config(folder, "frame: map", START_M, ["a", 1]), ["scenarios[0].goal", "metres"]),
           "random": (_config(folder, "frame: map", (0.5, 0.5), (3.5, 3.5)).replace(
               "{file: room.yaml}", "{random: {width: 10, height: 10, obstacles: 5}}"), ["frame", "map file"])}
    for name, (text, needles) in bad.items():
        (folder / f"{name}.yaml").write_text(text)
        with pytest.raises(InputError) as info:
            load_config(folder / f"{name}.yaml")
        message = str(info.value)
        assert f"{name}.yaml" in message and all(n in message for n in needles), (name, message)
    # through the CLI: one line, exit 2, no trial run
    rc, _, err = main_in_process(["run", str(folder / "off.yaml"), "--workers", "1", "--out", str(tmp_path / "x")])
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "off the map" in err, err
    assert not (tmp_path / "x").exists()


# ----------------------------------------------------------------------------- bad ends: one answer

def _refusals(ros_map, frame: str, start: str, goal: str) -> list[str]:
    """The one error line of plan and of simulate --map for these ends (exit 2, nothing on stdout),
    checked to be the same."""
    lines = []
    for command in ("plan", "simulate"):
        rc, out, err = main_in_process([command, "--map", str(ros_map), "--frame", frame, "--start", start,
                                        "--goal", goal, "--robot-radius", "0.1"])
        assert rc == 2 and out == "", (command, out, err)
        lines.append(err.strip().splitlines())
    assert lines[0] == lines[1]
    return lines[0]


@pytest.mark.parametrize("frame, start, said", [
    ("map", "-2.95,2.05", "(-2.95, 2.05) m (cell (0, 0))"),  # cell (0, 0): its centre 0.05 m from the edge
    ("cells", "0,0", "cell (0, 0)"),
])
def test_a_start_the_robot_does_not_fit_gets_one_answer_from_plan_and_simulate(ros_map, frame, start, said):
    """A start on the map's edge, where a robot of 0.1 m does not fit: plan and simulate refuse it
    alike (exit 2), naming --start in the frame it was given, the clearance there and what to change."""
    goal = "%g,%g" % GOAL_M if frame == "map" else "%d,%d" % GOAL_CELL
    assert _refusals(ros_map, frame, start, goal) == [
        f"error: {ros_map}: --start: a robot of radius 0.1 m does not fit at {said}: the nearest obstacle or the "
        "map's edge is 0.050 m from its centre; move the start or give a smaller --robot-radius"]


@pytest.mark.parametrize("frame, goal, said", [("map", "-1.13,2.33", "(-1.13, 2.33) m (cell (18, 3))"),
                                               ("cells", "18,3", "cell (18, 3)")])
def test_a_goal_inside_a_wall_gets_one_answer_from_plan_and_simulate(ros_map, frame, goal, said):
    start = "%g,%g" % START_M if frame == "map" else "%d,%d" % START_CELL
    assert _refusals(ros_map, frame, start, goal) == [f"error: {ros_map}: --goal: {said} is inside an obstacle; give a free goal"]


def test_a_goal_no_way_reaches_is_no_path_for_plan_and_refused_by_simulate_in_the_users_frame(tmp_path):
    """A wall across the whole map: plan's result is no_path (exit 1); simulate refuses the goal
    before driving (exit 2), naming both ends in metres."""
    occ = np.zeros((20, 40), bool)
    occ[:, 18:20] = True
    save_map(GridMap(occ, RES, (-2.95, 2.05)), tmp_path / "split.yaml")
    ends = ["--frame", "map", "--start", "%g,%g" % START_M, "--goal", "%g,%g" % GOAL_M, "--robot-radius", "0.1"]
    rc, data, _ = _plan(["--map", str(tmp_path / "split.yaml"), "--frame", "map", "--start", "%g,%g" % START_M,
                         "--goal", "%g,%g" % GOAL_M])
    assert rc == 1 and data["status"] == "no_path"
    rc, out, err = main_in_process(["simulate", "--map", str(tmp_path / "split.yaml"), *ends])
    assert rc == 2 and err.strip().splitlines() == [
        f"error: {tmp_path / 'split.yaml'}: --goal: (0.56, 2.58) m (cell (35, 5)) cannot be reached from the start "
        "(-2.47, 2.53) m (cell (5, 5)) by a robot of radius 0.1 m: no way through is wide enough; give a smaller "
        "--robot-radius or another goal"]
