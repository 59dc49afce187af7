"""Global planning: grid A*, line-of-sight pruning, cubic B-spline smoothing."""

from soadwa_cli.global_planning.astar import AStarResult, PlanStatus, astar
from soadwa_cli.global_planning.bspline import SmoothingResult, smooth_path
from soadwa_cli.global_planning.improved_astar import GlobalPlan, plan_global
from soadwa_cli.global_planning.pruning import prune_path
from soadwa_cli.global_planning.bench import bench_global  # noqa: E402 (uses the modules above)

__all__ = ["AStarResult", "PlanStatus", "astar", "prune_path", "SmoothingResult", "smooth_path",
           "GlobalPlan", "plan_global", "bench_global"]
