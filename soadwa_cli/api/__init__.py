"""The library API behind the CLI: each function does one user-level job and returns data.

Every name is importable as ``soadwa_cli.api.<name>``; the functions live in the modules below,
by the job they do:

* :mod:`~soadwa_cli.api.runs`: :func:`run_config` (``soadwa run``, ``soadwa ablate``) and
  :func:`run_sweep` (``soadwa sweep``);
* :mod:`~soadwa_cli.api.single`: :func:`plan_once` (``soadwa plan``) and :func:`simulate_once`
  (``soadwa simulate``);
* :mod:`~soadwa_cli.api.stats`: :func:`stats_files`, :func:`barn_files`, :func:`mission_files`, :func:`crowd_files` and :func:`compare_runs`
  (``soadwa stats``);
* :mod:`~soadwa_cli.api.catalog`: :func:`algorithm_listing` (``soadwa algorithms``) and the
  bundled configs and maps (``soadwa configs``);
* :mod:`~soadwa_cli.api.maps`: :func:`convert_map` and :func:`map_info` (``soadwa maps``);
* :mod:`~soadwa_cli.api.inputs`: the checks of what a user gives (X,Y, numbers, map paths).

Importing it loads neither pandas, scipy, matplotlib nor numba: each function imports the rest of
the library when it runs.
"""

from soadwa_cli.api.catalog import (BUNDLED_MAP_SUFFIXES, algorithm_listing, bundled_file, bundled_listing,
                                    bundled_text, copy_bundled)
from soadwa_cli.api.inputs import check_number, parse_cell, parse_endpoint, parse_point
from soadwa_cli.api.maps import convert_map, map_info
from soadwa_cli.api.runs import ABLATIONS, default_out_dir, run_config, run_sweep
from soadwa_cli.api.single import endpoints_json, plan_once, simulate_once
from soadwa_cli.api.stats import (barn_files, compare_runs, configured_reference, crowd_files, mission_files,
                               stats_files)

__all__ = [
    "ABLATIONS", "BUNDLED_MAP_SUFFIXES", "algorithm_listing", "barn_files", "bundled_file", "bundled_listing",
    "bundled_text", "check_number", "compare_runs", "configured_reference", "convert_map", "copy_bundled", "crowd_files",
    "default_out_dir", "endpoints_json", "map_info", "mission_files", "parse_cell", "parse_endpoint", "parse_point",
    "plan_once",
    "run_config", "run_sweep", "simulate_once", "stats_files",
]
