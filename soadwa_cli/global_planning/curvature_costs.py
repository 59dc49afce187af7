"""The curvature smoother's cost rule (:mod:`curvature_smoothing`, keyword ``costs``): the rule of
:mod:`cost_rule` (no curve sample in a cell costing more than the highest cost of the cells the key
polyline passes and of their eight neighbours), as a failed check.

:func:`apply_costs` turns a failure into a failed check
(:class:`~soadwa_cli.global_planning.curvature_check.Verdict`), which the smoother treats as it
treats a clearance failure: the samples join the constraints, the penalties grow, the search goes
on, and after the last round the status is ``curvature_unmet`` with the reason. (Without the
neighbours in the limit every replan on a 0.5 m map ended ``curvature_unmet``.)
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.global_planning.cost_rule import (  # re-exported: their former home
    POLYLINE_STEPS_PER_CELL,
    cell_costs,
    check_costs,
    cost_reason,
    cost_violations,
    polyline_cost_limit,
)
from soadwa_cli.global_planning.curvature_check import Verdict
from soadwa_cli.grids.grid import GridMap

__all__ = ["POLYLINE_STEPS_PER_CELL", "apply_costs", "cell_costs", "check_costs", "cost_reason", "cost_violations",
           "polyline_cost_limit"]


def apply_costs(verdict: Verdict, grid: GridMap, costs: np.ndarray, limit: int) -> Verdict:
    """The check's verdict with the cost rule: a curve sample in a cell costing more than `limit`
    fails it (reason: the highest such cost; the samples join the tight ones). A verdict that
    already failed keeps its reason and gains the samples."""
    bad = cost_violations(grid, costs, verdict.curve, limit)
    if not len(bad):
        return verdict
    tight = np.unique(np.concatenate([verdict.tight_samples, bad[bad < len(verdict.curve) - 1]]))
    if not verdict.ok:
        return Verdict(False, verdict.reason, verdict.curve, verdict.clearance, tight)
    worst = int(cell_costs(grid, costs, verdict.curve[bad]).max())
    return Verdict(False, cost_reason(worst, limit), verdict.curve, verdict.clearance, tight)
