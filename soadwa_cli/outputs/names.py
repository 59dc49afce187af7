"""The names of a results folder's parts: its manifest and internal folder, the staging folder,
lock file and replaced-folder prefix next to a target, and the files soadwa adds to a finished
folder later (the rules: :mod:`soadwa_cli.outputs`)."""

from __future__ import annotations

from pathlib import Path

MANIFEST = "manifest.json"
INTERNAL = ".soadwa"  # inside a staging folder: owner.json, the checkpoint, per-trial artifacts
OWNER = "owner.json"
#: files that soadwa adds to a finished results folder later (soadwa stats, soadwa plot)
LATER_FILES = ("stats_anova.csv", "stats_pairwise.csv", "stats_success.csv", "stats_points.csv",
               "stats_points_success.csv",
               "barn_summary.csv", "barn_pairs.csv", "barn.md", "barn_score_vs_difficulty.png",  # BARN runs
               "missions_summary.csv", "missions_pairs.csv",  # runs with drawn missions
               "crowd_density.csv")  # runs of the crowd experiment's kind
LATER_DIRS = ("figures",)


def staging_path(target: Path) -> Path:
    return target.parent / f".{target.name}.partial"


def lock_path(target: Path) -> Path:
    return target.parent / f".{target.name}.lock"


def old_prefix(target: Path) -> str:
    return f".{target.name}.old-"
