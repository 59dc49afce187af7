"""Write `configs/crowd_density.yaml`, the crowd experiment beyond the article (issue 15 item 5).

The design was fixed before any run of it was seen; the YAML's header and docs/guide.md ("Crowd
experiment") say the same:

* bases: the article's two dynamic scenarios, ``s1_dynamic_unknown`` and ``s2_dynamic_unknown`` of
  ``configs/scenarios.yaml`` (every key of theirs is kept: kind, map and, where given, start,
  goal and unknown obstacles), in that order;
* densities 2, 4, 8 and 16 pedestrians: the base scenario's own synced walkers first (up to the
  count, in their order, each exactly as the library writes it, its `mode` included), then
  ``random`` walkers up to the count (drawn per trial from the trial's seed by the rule of
  ``sim/scenario.py: random_walkers``, with its default speed, radius and distances);
* five pedestrian-model variants: ``linear`` (it ignores the robot by construction, so one
  variant), ``social_force`` and ``orca``, each with ``sees_robot: true`` and ``false``;
  ``at_end: turn_back`` (for the random walkers, and any walker without a mode of its own);
* so 2 maps x 5 variants x 4 densities = 40 scenarios, ordered map, variant, density and named
  ``<map>_<variant>_<density>``: ``s1_linear_2``, ``s1_sf_seen_8``, ``s2_orca_unseen_16``, ...;
* algorithms ``dwa``, ``soa_dwa`` and ``soa_dwa_plus``, and (issue 24) nav2's controllers ``dwb``,
  ``mppi`` and ``rpp``; profile article; reference ``soa_dwa``;
  ``unavailable_models: skip``, so that the default install (no pyrvo) runs the linear and social
  force scenarios and leaves the orca ones out with one note.

The number of trials (TRIALS) was chosen by the criterion fixed in advance: at least 10, and a
full ``soadwa run crowd_density`` of at most about 4 minutes on 2 workers. With the social force
step in numpy 10 trials took 4 min 6 s; with it compiled, 30 trials (the article's count per
cell) take 3 min 13 s (see the YAML header), so 30 it is.

Run from the repository root: ``python tools/author_crowd_density.py`` writes the config;
``--check`` only compares it with the committed file (exit status 1 if they differ). The output
is a pure function of this file and ``configs/scenarios.yaml``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "configs" / "scenarios.yaml"
OUTPUT = ROOT / "configs" / "crowd_density.yaml"

BASES = (("s1", "s1_dynamic_unknown"), ("s2", "s2_dynamic_unknown"))
DENSITIES = (2, 4, 8, 16)
# (name part, model, sees_robot): linear never reacts to the robot, so it has one variant
VARIANTS = (("linear", "linear", None), ("sf_seen", "social_force", True), ("sf_unseen", "social_force", False),
            ("orca_seen", "orca", True), ("orca_unseen", "orca", False))
ALGORITHMS = ("dwa", "soa_dwa", "soa_dwa_plus", "dwb", "mppi", "rpp")
TRIALS = 30
BASE_SEED = 2025
KEEP_TRAJECTORIES = 1  # one trajectory figure per scenario (40 scenarios)


def _read_library(path: Path = LIBRARY) -> dict:
    """The scenario library, read by soadwa's own loader (anchors resolved)."""
    sys.path.insert(0, str(ROOT))
    from soadwa_cli.yaml_loader import read_yaml_file

    return read_yaml_file(path)


def _flow(value) -> str:
    """A YAML flow form of plain data (numbers, strings, lists, mappings), as the library writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r}")


def scenarios(library: dict) -> list[dict]:
    """The 40 scenarios as mappings, in the config's order."""
    out = []
    for prefix, base_name in BASES:
        base = library[base_name]
        walkers = list(base.get("pedestrians") or [])
        rest = {k: v for k, v in base.items() if k != "pedestrians"}
        for part, model, sees in VARIANTS:
            for n in DENSITIES:
                own = walkers[:n]
                peds = {"model": model, **({} if sees is None else {"sees_robot": sees}), "at_end": "turn_back",
                        "walkers": own}
                if n > len(own):
                    peds["random"] = {"count": n - len(own)}
                out.append({"name": f"{prefix}_{part}_{n}", **rest, "pedestrians": peds})
    return out


HEADER = """\
# Beyond the article: the crowd experiment (issue 15 item 5). NOT an article table.
# Written by tools/author_crowd_density.py from configs/scenarios.yaml; do not edit by hand
# (run `python tools/author_crowd_density.py` again; tests check the two agree).
#
# Design, fixed before any run of it was seen (docs/guide.md, "Crowd experiment"):
# - the article's two dynamic scenarios s1_dynamic_unknown and s2_dynamic_unknown (their map,
#   start, goal and kind as the library has them);
# - 2, 4, 8 and 16 pedestrians: the scenario's own synced walkers first (up to the count, in
#   their order, as written there), topped up with `random` walkers drawn per trial from the
#   trial's seed (sim/scenario.py: random_walkers, its default speed, radius and distances);
# - models linear (ignores the robot: one variant), social_force and orca, each with the robot
#   seen and unseen (sees_robot true / false); at_end turn_back;
# - 2 maps x 5 variants x 4 densities = 40 scenarios, named <map>_<variant>_<density>;
# - dwa, soa_dwa and soa_dwa_plus, and nav2's dwb, mppi and rpp (added by issue 24), profile
#   article, reference soa_dwa.
# Trials: {trials}, by the criterion fixed in advance: at least 10, and a full `soadwa run
# crowd_density` of at most about 4 minutes on 2 workers. Measured {measured}.
# orca needs pyrvo (pip install 'soadwa[crowds]'); without it `unavailable_models: skip` leaves
# the orca scenarios out with one note, recorded in the manifest (`refuse` would stop the run).
"""
MEASURED = ("on the project's 2-core machine, with pyrvo and the social force step\n# compiled "
            "(tools/bench_crowd_speed.py): 1200 trials in 182 s, the whole command 3 min 13 s\n# (10 trials "
            "took 4 min 6 s with the step in numpy), with the first three algorithms only")


def render(library: dict | None = None) -> str:
    library = _read_library() if library is None else library
    lines = [HEADER.format(trials=TRIALS, measured=MEASURED).rstrip("\n"),
             "name: crowd_density",
             'description: "Beyond the article: success, collisions and social metrics against crowd density, '
             'per pedestrian model"',
             f"trials: {TRIALS}", f"base_seed: {BASE_SEED}", "profile: article",
             f"algorithms: [{', '.join(ALGORITHMS)}]", "reference_algorithm: soa_dwa",
             f"keep_trajectories: {KEEP_TRAJECTORIES}", "unavailable_models: skip", "scenarios:"]
    for sc in scenarios(library):
        lines.append(f"  - name: {sc['name']}")
        for key, value in sc.items():
            if key in ("name", "pedestrians"):
                continue
            lines.append(f"    {key}: {_flow(value)}")
        peds = sc["pedestrians"]
        lines.append("    pedestrians:")
        for key in ("model", "sees_robot", "at_end"):
            if key in peds:
                lines.append(f"      {key}: {_flow(peds[key])}")
        lines.append("      walkers:" + ("" if peds["walkers"] else " []"))
        lines += [f"        - {_flow(w)}" for w in peds["walkers"]]
        if "random" in peds:
            lines.append(f"      random: {_flow(peds['random'])}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed config, write nothing")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        same = OUTPUT.is_file() and OUTPUT.read_text() == text
        print(f"{OUTPUT.relative_to(ROOT)}: {'up to date' if same else 'DIFFERS from the generator'}")
        return 0 if same else 1
    OUTPUT.write_text(text)
    print(f"wrote {OUTPUT.relative_to(ROOT)} ({len(scenarios(_read_library()))} scenarios)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
