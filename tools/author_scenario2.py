"""Author the fixed map `maps/scenario2.txt` by a rule fixed before any SOA-DWA result was seen.

The article's "scenario 2" is a complex map: 24.3 % of its 30 x 30 cells occupied (219), start
(0, 0), goal (29, 29). It is not published. The article reports traditional DWA's metrics in all
three scenario2 kinds, so its goal-only DWA reached the goal there, and its traditional A* path
has 13.4 turning points. This tool draws candidate maps of a built environment from seeds 0, 1,
2, ... and keeps the first one that passes every acceptance test below. It never runs SOA-DWA or
any key-point-guided planner.

Candidate maps (an office floor: rooms, doors and furniture):

* three vertical and three horizontal walls, one cell thick, near x = 7, 14, 21 and y = 7, 14, 21
  (each moved by -1, 0 or +1 cell), make 4 x 4 rooms; every wall segment between two crossings
  (or a crossing and the border) has one door two cells wide at a random place;
* furniture: blocks of 2-4 cells a side dropped uniformly, each at least one free cell away from
  every wall and block and out of the 3 x 3 yards at the start and the goal corners, until the
  count reaches 219; the last block is cut to the exact count, row by row.

Two families of candidates were tried before and dropped because no seed passed test 2 (their
straightest shortest A* paths turned too rarely): rectangles of 2-6 cells dropped anywhere with
2-cell streets (seeds 0-59: 3-9 turning points), and buildings in staggered rows with 2-3 cell
streets (seeds 0-79: 3-7 turning points). Neither ran any DWA on a map that passed test 2.

Acceptance tests, in this order (the first failing one rejects the seed):

1. exactly 219 occupied cells; start and goal free and joined for the robot radius (0.3 m);
2. traditional A* (4-connected, the default straight tie-break) has within 2 of the article's
   13.4 turning points, measured with the default metric thresholds;
3. goal-only traditional DWA (`dwa`, default robot and weights, the article profile) reaches the
   goal in at least 80 % of 20 static-known trials drawn with the selection seed 4242 (not the
   tables' seed 2025).

Run from the repository root: ``python tools/author_scenario2.py [--write]``. It prints every
seed it tried with the test that rejected it; with ``--write`` it writes the accepted map.
``--check FILE --paper-turns N`` runs tests 2 and 3 on another map (scenario1 passes both with
N = 7.1, its Table 3 value).

``--placements`` prints, for the accepted map, the unknown obstacles and pedestrians of the
scenario library (``configs/scenarios.yaml``), placed by a rule on the article profile's improved
A* path (its sampled curve), fixed before any closed-loop result on the map was seen:

* unknown obstacles: two blocks on the path, searched forward from one third and from two thirds
  of its arc length in steps of 1 %: at each step the largest of a 2 x 2, 2 x 1, 1 x 2 and 1 x 1
  block centred nearest the path point that is isolated (no other obstacle in the ring of cells
  around it, so a reactive planner can pass it on either side and no pocket forms with a wall)
  is kept, if the robot's way round it is short (the geodesic start-goal distance on the true
  map, for the robot radius, at most 4 m longer than on the known map) and goal-only traditional
  DWA still reaches the goal in at least 80 % of 20 static-unknown trials (selection seed 4242);
* pedestrians: one walking across the path at 30 % of its arc length (back and forth, 0.7 m/s)
  and one at 60 % (once, 0.5 m/s), each on a segment through the path point perpendicular to the
  path there, 2 m to each side, shortened in 0.25 m steps until the segment keeps 0.35 m from
  every obstacle (at least 1 m to each side, or the point moves on by 5 %); the pair is then
  checked like the blocks (goal-only DWA reaches the goal in at least 80 % of 20 dynamic-unknown
  selection trials), moving both on by 5 % until it passes.

The block rule was revised twice after closed-loop runs on the map; both revisions are tests
of the inputs, not of any planner's result. The first version (2 x 2 blocks at 40 % and 75 %,
the detour test alone) put a block against a room wall where goal-only DWA and SOA-DWA were
stuck in all of 10 trials: the goal-only DWA test was added. The second version still put both
blocks against walls, where every global-path-guided method (both fusion stand-ins and SOA-DWA)
was stuck in all 30 trials of the Figure 15 scenario: blocks touching a wall make pockets that no
non-replanning planner escapes, so the isolation test was added and the searches start at the
thirds of the path.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

from soadwa_cli.experiments.config import ExperimentConfig, MapSpec, ScenarioConfig
from soadwa_cli.experiments.runner import run_experiment
from soadwa_cli.global_planning import plan_global
from soadwa_cli.grids.formats import format_text_map
from soadwa_cli.grids.grid import GridMap, reachable
from soadwa_cli.metrics import MetricThresholds, measure_path

SIZE = 30
OBSTACLES = 219
START, GOAL = (0, 0), (29, 29)
YARD = 3
ROOM = 7
DOOR = 2
PAPER_ASTAR_TURNS = 13.4
TURN_TOLERANCE = 2.0
DWA_MIN_SUCCESS = 0.8
SELECTION_SEED = 4242
SELECTION_TRIALS = 20


def candidate(seed: int) -> np.ndarray:
    """occupancy[y, x] of candidate map `seed` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((SIZE, SIZE), bool)
    keep_out = np.zeros_like(occ)
    keep_out[:YARD, :YARD] = True
    keep_out[-YARD:, -YARD:] = True
    xs = [ROOM * i + int(rng.integers(-1, 2)) for i in (1, 2, 3)]
    ys = [ROOM * i + int(rng.integers(-1, 2)) for i in (1, 2, 3)]
    occ[:, xs] = True
    occ[ys, :] = True
    edges_y, edges_x = [-1, *ys, SIZE], [-1, *xs, SIZE]
    for x in xs:  # one door in every wall segment between two crossings (or a crossing and the border)
        for lo, hi in zip(edges_y[:-1], edges_y[1:]):
            d = int(rng.integers(lo + 1, hi - 1))
            occ[d:d + DOOR, x] = False
    for y in ys:
        for lo, hi in zip(edges_x[:-1], edges_x[1:]):
            d = int(rng.integers(lo + 1, hi - 1))
            occ[y, d:d + DOOR] = False
    occ &= ~keep_out
    # furniture: blocks of 2-4 cells a side, at least one free cell from every wall and block
    reserved = ndimage.binary_dilation(occ, np.ones((3, 3), bool)) | keep_out
    for _ in range(20000):
        left = OBSTACLES - int(occ.sum())
        if left <= 0:
            break
        w, h = rng.integers(2, 5, size=2)
        x, y = rng.integers(0, SIZE - w + 1), rng.integers(0, SIZE - h + 1)
        if reserved[y:y + h, x:x + w].any():
            continue
        block = np.zeros((h, w), bool).ravel()
        block[:min(left, w * h)] = True  # the last block is cut to the exact count, row by row
        occ[y:y + h, x:x + w] |= block.reshape(h, w)
        reserved[max(0, y - 1):y + h + 1, max(0, x - 1):x + w + 1] = True
    return occ


def astar_turns(grid: GridMap) -> int:
    plan = plan_global(grid, START, GOAL, "astar", 4, 0.3)
    return measure_path(plan.path, plan.output_points, MetricThresholds()).turning_points


def dwa_success(path: Path) -> float:
    sc = ScenarioConfig(name="candidate", map=MapSpec(file=str(path.resolve())), start=START, goal=GOAL)
    cfg = ExperimentConfig(scenarios=[sc], algorithms=["dwa"], name="author_scenario2", trials=SELECTION_TRIALS,
                           base_seed=SELECTION_SEED, keep_trajectories=0, source=str(path), base_dir=str(path.parent))
    return float(run_experiment(cfg, workers=2).trials["success"].mean())


def _geodesic(occupancy: np.ndarray) -> float:
    from soadwa_cli.sim.episode import geodesic_to_goal

    grid = GridMap(occupancy)
    blocked = grid.inflated(0.3)
    return float(geodesic_to_goal(GridMap(blocked), GOAL)[START[1], START[0]])


def dwa_success_with(occ: np.ndarray, unknown: list, pedestrians: list) -> float:
    """Goal-only DWA's success over the selection trials on `occ` with these unknown blocks and
    pedestrians (the test of the placements)."""
    from soadwa_cli.experiments.config import PedestrianConfig

    path = Path("results") / "author_scenario2_candidate.txt"
    path.parent.mkdir(exist_ok=True)
    path.write_text(format_text_map(occ))
    kind = "dynamic_unknown" if pedestrians else "static_unknown"
    peds = [PedestrianConfig(a=tuple(map(float, a)), b=tuple(map(float, b)), speed=speed, mode=mode)
            for a, b, speed, mode in pedestrians]
    sc = ScenarioConfig(name="candidate", map=MapSpec(file=str(path.resolve())), start=START, goal=GOAL, kind=kind,
                        unknown_obstacles=[tuple(u) for u in unknown], pedestrians=peds)
    cfg = ExperimentConfig(scenarios=[sc], algorithms=["dwa"], name="author_scenario2", trials=SELECTION_TRIALS,
                           base_seed=SELECTION_SEED, keep_trajectories=0, source=str(path), base_dir=str(path.parent))
    try:
        return float(run_experiment(cfg, workers=2).trials["success"].mean())
    finally:
        path.unlink(missing_ok=True)


def placements(occ: np.ndarray) -> str:
    """The scenario-library entries for map `occ` by the rule of the module docstring (YAML text)."""
    from soadwa_cli.grids.geometry import segment_clearance

    grid = GridMap(occ)
    plan = plan_global(grid, START, GOAL, "improved_astar", 4, 0.3, pruning="two_pass", smoothing="bspline")
    curve = plan.path
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(curve, axis=0).T))])

    def at(fraction: float) -> tuple[np.ndarray, np.ndarray]:
        i = int(np.searchsorted(arc, fraction * arc[-1]))
        i = min(max(i, 1), len(curve) - 1)
        d = curve[i] - curve[i - 1]
        return curve[i], d / np.hypot(*d)

    base = _geodesic(occ)
    blocks: list[list[int]] = []

    def isolated(x0: int, y0: int, w: int, h: int, truth: np.ndarray) -> bool:
        if x0 < 1 or y0 < 1 or x0 + w > SIZE - 1 or y0 + h > SIZE - 1:
            return False
        return not truth[y0 - 1:y0 + h + 1, x0 - 1:x0 + w + 1].any()

    for start in (1 / 3, 2 / 3):
        found = False
        for step in range(int((0.95 - start) * 100)):
            point, _ = at(start + step / 100)
            truth = occ.copy()
            for r in blocks:
                truth[r[1]:r[3] + 1, r[0]:r[2] + 1] = True
            for w, h in ((2, 2), (2, 1), (1, 2), (1, 1)):
                x0, y0 = int(round(point[0] - (w - 1) / 2)), int(round(point[1] - (h - 1) / 2))
                block = [x0, y0, x0 + w - 1, y0 + h - 1]
                if not isolated(x0, y0, w, h, truth):
                    continue
                trial = truth.copy()
                trial[y0:y0 + h, x0:x0 + w] = True
                if _geodesic(trial) <= base + 4.0 and dwa_success_with(occ, blocks + [block], []) >= DWA_MIN_SUCCESS:
                    blocks.append(block)
                    found = True
                break
            if found:
                break

    def pedestrian(fraction: float, speed: float, mode: str):
        while fraction < 0.95:
            point, direction = at(fraction)
            normal = np.array([-direction[1], direction[0]])
            half = 2.0
            while half >= 1.0 and segment_clearance(grid, point - half * normal, point + half * normal) < 0.35:
                half -= 0.25
            if half >= 1.0:
                return (point - half * normal).round(2), (point + half * normal).round(2), speed, mode
            fraction += 0.05
        return None

    shift = 0.0
    peds = []
    while shift < 0.3:
        peds = [p for p in (pedestrian(0.30 + shift, 0.7, "patrol"), pedestrian(0.60 + shift, 0.5, "once")) if p]
        if dwa_success_with(occ, [], peds) >= DWA_MIN_SUCCESS:
            break
        shift += 0.05
    lines = ["unknown_obstacles:"] + [f"  - {b}" for b in blocks] + ["pedestrians:"]
    for a, b, speed, mode in peds:
        extra = "" if mode == "patrol" else ", mode: once"
        lines.append(f"  - {{a: [{a[0]:.2f}, {a[1]:.2f}], b: [{b[0]:.2f}, {b[1]:.2f}], speed: {speed}{extra}}}")
    return "\n".join(lines)


def check(path: Path, paper_turns: float) -> int:
    from soadwa_cli.grids.formats import load_map

    grid = load_map(path)
    turns = astar_turns(grid)
    rate = dwa_success(path)
    turns_ok = abs(turns - paper_turns) <= TURN_TOLERANCE
    print(f"{path}: A* turning points {turns} vs the article's {paper_turns} (test 2: {'pass' if turns_ok else 'fail'}), "
          f"goal-only DWA success {rate:.2f} (test 3: {'pass' if rate >= DWA_MIN_SUCCESS else 'fail'})")
    return 0 if turns_ok and rate >= DWA_MIN_SUCCESS else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="write the accepted map to maps/scenario2.txt")
    parser.add_argument("--max-seed", type=int, default=400)
    parser.add_argument("--check", type=Path, help="run tests 2 and 3 on this map instead")
    parser.add_argument("--paper-turns", type=float, default=PAPER_ASTAR_TURNS,
                        help="with --check: the article's A* turning points for that map (scenario1: 7.1)")
    parser.add_argument("--placements", action="store_true", help="print the scenario-library placements")
    args = parser.parse_args(argv)
    if args.check is not None:
        return check(args.check, args.paper_turns)
    tmp = Path("results") / "author_scenario2_candidate.txt"
    tmp.parent.mkdir(exist_ok=True)
    for seed in range(args.max_seed):
        occ = candidate(seed)
        grid = GridMap(occ, name=f"candidate{seed}")
        if int(occ.sum()) != OBSTACLES or not reachable(grid, START, GOAL, 0.3):
            print(f"seed {seed}: rejected by test 1 ({int(occ.sum())} cells, reachable: "
                  f"{reachable(grid, START, GOAL, 0.3)})")
            continue
        turns = astar_turns(grid)
        if abs(turns - PAPER_ASTAR_TURNS) > TURN_TOLERANCE:
            print(f"seed {seed}: rejected by test 2 (A* turning points {turns})")
            continue
        tmp.write_text(format_text_map(occ))
        rate = dwa_success(tmp)
        if rate < DWA_MIN_SUCCESS:
            print(f"seed {seed}: rejected by test 3 (goal-only DWA success {rate:.2f})")
            continue
        print(f"seed {seed}: accepted (A* turning points {turns}, goal-only DWA success {rate:.2f})")
        print(format_text_map(occ))
        if args.placements:
            print(placements(occ))
        if args.write:
            header = (f"; scenario2: authored by tools/author_scenario2.py, seed {seed} (the first to pass its "
                      f"acceptance tests)\n; {OBSTACLES} of {SIZE * SIZE} cells occupied, start {START}, goal {GOAL}\n")
            Path("maps/scenario2.txt").write_text(header + format_text_map(occ))
        tmp.unlink(missing_ok=True)
        return 0
    tmp.unlink(missing_ok=True)
    print("no seed passed", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
