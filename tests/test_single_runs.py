"""Robot and settings on every command (issue 9 item 3): the corridor test of a small robot on a
fine ROS map, `--config` on plan and simulate, `--set` validated like the YAML and recorded in the
manifest (run, ablate, reproduce too), and `--plot`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from soadwa_cli import api
from soadwa_cli.errors import InputError

RES = 0.1


def corridor_map(folder: Path, width_m: float, res: float = RES, name: str | None = None) -> Path:
    """A ROS map, 4 m x 2 m with its corner at (-1, -0.5): a wall 1 m thick across the middle with
    one corridor `width_m` wide through it, centred on y = 0.5 m."""
    name = name or f"corridor_{int(round(width_m * 100))}"
    width, height = int(round(4.0 / res)), int(round(2.0 / res))
    cells = int(round(width_m / res))
    occ = np.zeros((height, width), bool)
    x0, x1 = int(round(1.5 / res)), int(round(2.5 / res))
    occ[:, x0:x1] = True
    low = height // 2 - cells // 2
    occ[low:low + cells, x0:x1] = False
    Image.fromarray(np.where(occ, 0, 254).astype(np.uint8)[::-1], "L").save(folder / f"{name}.pgm")
    path = folder / f"{name}.yaml"
    path.write_text(f"image: {name}.pgm\nresolution: {res}\norigin: [-1.0, -0.5, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return path


START, GOAL = (5, 10), (35, 10)  # cells either side of the wall, on the corridor's axis (y = 0.55 m)


def robot_config(folder: Path) -> Path:
    """A small robot: radius 0.2 m; the DWA's margin 0.02 m (the default 0.05 m would make a 0.5 m
    corridor exactly as wide as the DWA's 0.25 m reach on each side)."""
    path = folder / "robot.yaml"
    path.write_text("robot:\n  radius_m: 0.2\n  max_speed: 0.6\ndwa:\n  safety_margin_m: 0.02\n")
    return path


# ----------------------------------------------------------------------------- the corridor

def test_small_robot_passes_a_wide_corridor_and_not_a_narrow_one(tmp_path):
    wide = corridor_map(tmp_path, 0.5)
    plan = api.plan_once(str(wide), START, GOAL, "improved_astar", robot_radius=0.2)
    assert plan["status"] == "found" and plan["settings"]["robot_radius_m"] == 0.2
    path = np.array(plan["path"])
    assert path[:, 0].min() < 0.5 and path[:, 0].max() > 1.5  # it goes through the wall's corridor
    # 0.35 m cannot be drawn in 0.1 m cells: 0.3 m and 0.4 m corridors (a diameter of 0.4 m does not fit
    # between walls 0.4 m apart), and 0.35 m exactly on a 0.05 m map
    for narrow, start, goal in ((corridor_map(tmp_path, 0.3), START, GOAL), (corridor_map(tmp_path, 0.4), START, GOAL),
                                (corridor_map(tmp_path, 0.35, res=0.05), (10, 20), (70, 20))):
        assert api.plan_once(str(narrow), start, goal, "improved_astar", robot_radius=0.2)["status"] == "no_path"
    assert api.plan_once(str(corridor_map(tmp_path, 0.5, res=0.05, name="fine")), (10, 20), (70, 20), "astar",
                         robot_radius=0.2)["status"] == "found"
    # a larger robot does not pass the 0.5 m corridor
    assert api.plan_once(str(wide), START, GOAL, "astar", robot_radius=0.26)["status"] == "no_path"


def test_small_robot_episode_reaches_the_goal_through_the_corridor(tmp_path):
    wide = corridor_map(tmp_path, 0.5)
    result = api.simulate_once(str(robot_config(tmp_path)), "soa_dwa", map_file=str(wide), start=START, goal=GOAL)
    assert result["outcome"] == "reached", result["failure_reason"]
    traj = np.array(result["trajectory"])
    assert traj[:, 0].max() > 1.5 and result["metrics"]["min_clearance_m"] > 0
    assert result["settings"]["robot_radius_m"] == 0.2


def test_corridor_exit_codes_through_the_cli(tmp_path, run_cli):
    wide, narrow = corridor_map(tmp_path, 0.5), corridor_map(tmp_path, 0.3)
    robot = robot_config(tmp_path)
    cells = ["--start", "5,10", "--goal", "35,10"]
    rc, out, err = run_cli("plan", "--map", wide, *cells, "--robot-radius", "0.2", "--json")
    assert rc == 0 and json.loads(out)["status"] == "found"
    rc, out, err = run_cli("plan", "--map", narrow, *cells, "--robot-radius", "0.2", "--json")
    assert rc == 1 and json.loads(out)["status"] == "no_path"
    rc, out, err = run_cli("simulate", "--map", wide, *cells, "--config", robot)
    assert rc == 0 and "reached" in out, out + err
    rc, out, err = run_cli("simulate", "--map", narrow, *cells, "--config", robot)
    assert rc == 2 and err.strip().splitlines() == [
        f"error: {narrow}: --goal: cell (35, 10) cannot be reached from the start cell (5, 10) by a robot of radius "
        "0.2 m: no way through is wide enough; give a smaller --robot-radius or another goal"]


# ----------------------------------------------------------------------------- --config on plan and simulate

def test_plan_takes_a_configs_settings_and_the_named_options_win(tmp_path):
    cfg = tmp_path / "settings.yaml"
    cfg.write_text("profile: soadwa\nrobot: {radius_m: 0.25}\nglobal_planner: {connectivity: 8}\n"
                   "metrics: {min_turn_angle_deg: 20}\nscenarios: []\nalgorithms: [astar]\n")
    out = api.plan_once("scenario1", (0, 0), (29, 29), config=str(cfg))
    s = out["settings"]
    assert (s["robot_radius_m"], s["connectivity"], s["pruning"], s["smoothing"], s["profile"]) == \
        (0.25, 8, "shortest", "curvature", "soadwa")
    assert out["metric_thresholds"]["min_turn_angle_deg"] == 20
    out = api.plan_once("scenario1", (0, 0), (29, 29), config=str(cfg), robot_radius=0.3, connectivity=4,
                        pruning="two_pass", smoothing="bspline", sets=["robot.radius_m=0.1"])
    s = out["settings"]
    assert (s["robot_radius_m"], s["connectivity"], s["pruning"], s["smoothing"]) == (0.3, 4, "two_pass", "bspline")
    # the profile option: the article's defaults unless a config sets them
    s = api.plan_once("scenario1", (0, 0), (29, 29), profile="soadwa")["settings"]
    assert (s["pruning"], s["smoothing"]) == ("shortest", "curvature")
    s = api.plan_once("scenario1", (0, 0), (29, 29))["settings"]
    assert (s["pruning"], s["smoothing"], s["profile"], s["robot_radius_m"]) == \
        ("turning_reconnect", "bspline", "article", 0.3)
    # the pruning and smoothing options change the plan
    a = api.plan_once("scenario2", (0, 0), (29, 29), pruning="two_pass")
    b = api.plan_once("scenario2", (0, 0), (29, 29), pruning="shortest", smoothing="curvature")
    assert a["key_points"] != b["key_points"] or a["path"] != b["path"]


def test_plan_config_errors_name_the_file_or_option(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: {radius_m: 0.2}\nrobbot: 1\n")
    with pytest.raises(InputError, match="bad.yaml: unknown key 'robbot'"):
        api.plan_once("scenario1", (0, 0), (29, 29), config=str(bad))
    bad.write_text("robot: {radius_m: .nan}\n")
    with pytest.raises(InputError, match="bad.yaml: key 'robot.radius_m': must be a finite number"):
        api.plan_once("scenario1", (0, 0), (29, 29), config=str(bad))
    with pytest.raises(InputError, match="config file not found"):
        api.plan_once("scenario1", (0, 0), (29, 29), config=str(tmp_path / "none.yaml"))
    for kwargs, expected in (({"pruning": "best"}, "--pruning: expected one of two_pass, turning_reconnect, shortest"),
                             ({"smoothing": "none"}, "--smoothing"), ({"profile": "mine"}, "--profile"),
                             ({"connectivity": 6}, "--connectivity"), ({"robot_radius": -1.0}, "--robot-radius"),
                             ({"unknown_as": "x"}, "--unknown-as"), ({"plot": "a.jpg"}, "--plot: expected a .png")):
        with pytest.raises(InputError, match=expected):
            api.plan_once("scenario1", (0, 0), (29, 29), **kwargs)
    with pytest.raises(InputError, match="closed-loop algorithm"):
        api.plan_once("scenario1", (0, 0), (29, 29), "soa_dwa")


def test_simulate_map_takes_a_configs_settings(tmp_path):
    cfg = tmp_path / "robot.yaml"
    cfg.write_text("robot: {radius_m: 0.25, max_speed: 0.7}\nsimulation: {max_time_s: 120}\n")
    result = api.simulate_once(str(cfg), "soa_dwa", map_file="scenario1", start=(0, 0), goal=(29, 29))
    assert result["settings"]["robot_radius_m"] == 0.25 and result["outcome"] == "reached"
    traj, times = np.array(result["trajectory"]), np.array(result["times"])
    speeds = np.hypot(*np.diff(traj[:, :2], axis=0).T) / np.diff(times)
    assert speeds.max() <= 0.7 + 0.01  # the config's max_speed
    result = api.simulate_once(str(cfg), "soa_dwa", map_file="scenario1", start=(0, 0), goal=(29, 29),
                               robot_radius=0.2)
    assert result["settings"]["robot_radius_m"] == 0.2
    # with a run config: --robot-radius and --set change that config
    result = api.simulate_once("table5_soa_dwa", "soa_dwa", robot_radius=0.28, sets=["dwa.weights.heading=2.5"])
    assert result["settings"]["robot_radius_m"] == 0.28
    assert result["settings"]["sets"] == ["dwa.weights.heading=2.5", "robot.radius_m=0.28"]


# ----------------------------------------------------------------------------- --set

@pytest.mark.parametrize("setting, expected", [
    ("robot.radius_m=-1", "key 'robot.radius_m': must be >= 0.0"),
    ("robot.radius_m=.nan", "key 'robot.radius_m': must be a finite number"),
    ("robot.radiusm=0.2", "unknown key 'robot.radiusm'"),
    ("dwa.weights.heading=lots", "key 'dwa.weights.heading': expected a number"),
    ("global_planner.pruning=best", "key 'global_planner.pruning': expected one of"),
    ("nothing", "--set: expected KEY=VALUE"),
    ("a..b=1", "is not a dotted config key"),
    ("robot=[1", "the value is not valid YAML"),
])
def test_set_is_validated_like_the_yaml_on_every_command(tmp_path, setting, expected):
    with pytest.raises(InputError, match=expected):
        api.plan_once("scenario1", (0, 0), (29, 29), sets=[setting])
    with pytest.raises(InputError, match=expected):
        api.simulate_once(None, "soa_dwa", map_file="scenario1", start=(0, 0), goal=(29, 29), sets=[setting])
    with pytest.raises(InputError, match=expected):
        api.simulate_once("table5_soa_dwa", "soa_dwa", sets=[setting])
    with pytest.raises(InputError, match=expected):
        api.run_config("table3_ablation_astar", trials=1, workers=1, out=tmp_path / "res", sets=[setting])
    assert not (tmp_path / "res").exists() and not list(tmp_path.glob(".res*"))


def test_set_errors_without_a_config_name_the_option(tmp_path):
    with pytest.raises(InputError) as info:
        api.plan_once("scenario1", (0, 0), (29, 29), sets=["robot.radius_m=20"])
    assert str(info.value) == "--set: key 'robot.radius_m': must be <= 10.0, got 20.0"


def test_set_on_run_and_ablate_is_applied_and_recorded(tmp_path, run_cli):
    rc, out, err = run_cli("run", "table3_ablation_astar", "--trials", "1", "--workers", "1", "--out", tmp_path / "a",
                           "--set", "robot.radius_m=0.25", "--set", "global_planner.safety_margin_m=0.04")
    assert rc == 0, err
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert manifest["config"]["sets"] == ["robot.radius_m=0.25", "global_planner.safety_margin_m=0.04"]
    assert manifest["config"]["robot"]["radius_m"] == 0.25
    assert manifest["config"]["global_planner"]["safety_margin_m"] == 0.04
    assert "--set robot.radius_m=0.25" in manifest["command_line"]
    rc, out, err = run_cli("ablate", "astar", "--trials", "1", "--workers", "1", "--out", tmp_path / "b",
                           "--set", "scenarios[0].goal=[28, 29]")
    assert rc == 0, err
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["config"]["scenarios"][0]["goal"] == [28, 29] and manifest["config"]["sets"] == [
        "scenarios[0].goal=[28, 29]"]
    rc, out, err = run_cli("run", "table3_ablation_astar", "--trials", "1", "--out", tmp_path / "c",
                           "--set", "robot.radius_m=11")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "robot.radius_m" in err
    assert not (tmp_path / "c").exists()


def test_reproduce_passes_the_sets_to_every_experiment(tmp_path, monkeypatch):
    from soadwa_cli.analysis import report
    from soadwa_cli.analysis import reproduce as rep_module

    # four quick experiments in place of the article's, run and reported (the report's parameters
    # read the fourth)
    four = [("Table 1", "table1_random_astar"), ("Table 3", "table3_ablation_astar"),
            ("MovingAI", "movingai_benchmark"), ("Table 6", "table6_lab")]
    monkeypatch.setattr(rep_module, "EXPERIMENTS", four)
    monkeypatch.setattr(report, "EXPERIMENTS", four)
    sets = ["robot.radius_m=0.25", "global_planner.safety_margin_m=0.04"]
    rep = rep_module.reproduce(tmp_path / "rep", trials=1, workers=1, figures=False, sets=sets)
    manifest = json.loads((rep.out_dir / "manifest.json").read_text())
    assert manifest["sets"] == sets
    for _, name in rep_module.EXPERIMENTS:
        sub = json.loads((rep.out_dir / name / "manifest.json").read_text())
        assert sub["config"]["sets"] == sets and sub["config"]["robot"]["radius_m"] == 0.25, name
    assert "robot.radius_m=0.25" in (rep.out_dir / "report.md").read_text()


def test_cli_set_on_reproduce_is_validated(tmp_path, run_cli):
    rc, out, err = run_cli("reproduce", "--quick", "--out", tmp_path / "r", "--set", "dwa.weights.heading=-2")
    assert rc == 2 and "dwa.weights.heading" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


# ----------------------------------------------------------------------------- --plot

def _png_size(path: Path) -> tuple[int, int]:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


def test_plan_and_simulate_plots(tmp_path, run_cli):
    wide = corridor_map(tmp_path, 0.5)
    rc, out, err = run_cli("plan", "--map", wide, "--start", "5,10", "--goal", "35,10", "--robot-radius", "0.2",
                           "--plot", tmp_path / "plan.png")
    assert rc == 0 and _png_size(tmp_path / "plan.png")[0] > 400 and "wrote" in err
    # no path: still a figure (map, start, goal and the outcome), and exit status 1
    rc, out, err = run_cli("plan", "--map", corridor_map(tmp_path, 0.3), "--start", "5,10", "--goal", "35,10",
                           "--robot-radius", "0.2", "--plot", tmp_path / "none.png")
    assert rc == 1 and (tmp_path / "none.png").is_file()
    ped = "scenarios[0].pedestrians=[{a: [2.8, -0.3], b: [2.8, 1.3], sync: false}]"
    rc, out, err = run_cli("simulate", "--map", wide, "--start", "5,10", "--goal", "35,10", "--config",
                           robot_config(tmp_path), "--set", "scenarios[0].kind=dynamic_unknown", "--set", ped,
                           "--plot", tmp_path / "episode.png", "--json")
    assert rc == 0, err
    assert json.loads(out)["plot"] == str(tmp_path / "episode.png") and _png_size(tmp_path / "episode.png")
    # a run config's episode with unknown obstacles and pedestrians
    rc, out, err = run_cli("simulate", "table5_soa_dwa", "--scenario", "s2_dynamic_unknown", "--plot",
                           tmp_path / "t5.png")
    assert rc == 0 and (tmp_path / "t5.png").is_file(), err
    # never over a file that is not a PNG
    mine = tmp_path / "mine.png"
    mine.write_text("not a picture")
    rc, out, err = run_cli("plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--plot", mine)
    assert rc == 2 and "not a PNG image; not replacing it" in err and mine.read_text() == "not a picture"
    rc, out, err = run_cli("plan", "--map", "scenario1", "--start", "0,0", "--goal", "29,29", "--plot",
                           tmp_path / "no" / "x.png")
    assert rc == 2 and "does not exist" in err
    assert not list(tmp_path.glob(".*.png"))


def test_plot_shows_unknown_cells_of_a_ros_map(tmp_path):
    """The figure of a plan on a ROS map with unknown cells greys them (pixels of the drawn map)."""
    occ = np.zeros((20, 20), np.uint8) + 254
    occ[:, 8:10] = 0
    occ[14:20, 0:6] = 205  # an unknown block: image rows 14-19 (the picture's bottom) are our y 0-5
    Image.fromarray(occ, "L").save(tmp_path / "u.pgm")
    (tmp_path / "u.yaml").write_text("image: u.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    result = api.plan_once(str(tmp_path / "u.yaml"), (10, 10), (18, 18), "astar", robot_radius=0.2,
                           unknown_as="free", plot=tmp_path / "u.png")
    assert result["status"] == "found"
    with Image.open(tmp_path / "u.png") as im:
        pixels = np.asarray(im.convert("RGB"))
    grey = (np.abs(pixels.astype(int) - [0xc8, 0xc8, 0xc8]).sum(axis=2) < 6)
    assert grey.sum() > 500  # the unknown block is drawn in its own grey
