"""The curvature smoother's parameters (:mod:`curvature_smoothing`): the samples, weights and
margins of its objective and penalties (:mod:`curvature_problem`), its rounds and
Levenberg-Marquardt steps, its start (:mod:`curvature_start`) and its check
(:mod:`curvature_check`).

The parameters were chosen on 40 random maps that are not Table 1's (seed stream [777, i]):
the fewest optimiser evaluations at 100 % success and the shortest mean length found. A later
speed-up (the damping factors MU_DOWN and MU_UP, one window for the whole curve, the step limit
without a clearance-based widening) was timed on the 60 Table 1 maps of seed 2025 and the fixed
maps, for CPU time only; it changed the curves of soadwa's rows slightly (mean length on those
maps 48.12 m, was 48.07 m) and none of the article's. The stop rule STOP_* (a round ends when
the cost creeps while the samples keep most of the margins) was chosen for the 300 x 300 bench's
CPU time against tools/soadwa_curve_quality.py's criterion, fixed before: every plan found stays
found and passes the check, curve length +0.5 % at most in the median and +2 % on any plan. It
measured +0.02 % in the median and +1.4 % at most over 92 plans (23 random 300 x 300 maps, the
soadwa rows of table1, table3, table5, table6), the 300 x 300 maps +0.17 % at most.
The taut start's band (BAND_*: iterations, tension, margin) was chosen the same way, for the
number of search evaluations on 13 random 300 x 300 maps (seeds 0-2, 100-109: 563 state
evaluations without it, 262 with it) against the same criterion: +0.08 % in the median and
+0.75 % at most over the 92 plans.
"""

from __future__ import annotations

OPT_SAMPLES = 6  # q: samples per knot span in the optimisation
W_BEND = 0.01  # m: weight of the bending energy against the length
W_SPEED = 0.05  # weight x spacing of the speed energy sum |C'|^2 / q, which keeps the parameterisation even
W_CLEAR = 1.0e3  # 1/m: clearance penalty
W_KAPPA = 1.0e2  # m: curvature penalty
CLEAR_MARGIN_M = 0.02  # the optimiser keeps this much more than the robot radius
KAPPA_MARGIN = 0.92  # and curvature below this fraction of 1 / r_min
ROUNDS = 5  # exact checks (each failed one adds constraints and raises the penalties)
MAX_ITER = 40  # Levenberg-Marquardt steps per round
TOL = 1e-5  # relative decrease of the cost at which a round stops
STOP_STEPS = 3  # a round also stops when the cost fell by less than STOP_TOL over the last STOP_STEPS steps
STOP_TOL = 1e-3  # (relative) while every optimisation sample keeps STOP_SLACK of the margins:
STOP_SLACK = 0.75  # kappa - kappa_t <= STOP_SLACK (1 / r_min - kappa_t) and clear_t - d <= STOP_SLACK CLEAR_MARGIN_M
MAX_STEP_M = 0.1  # no control point moves farther than this in one step
WINDOW_CP = 4096  # control points optimised together
WINDOW_OVERLAP = 16  # shared by consecutive windows
SPACING_PER_RADIUS = 2.0  # control point spacing of the start, in minimum turning radii
FILLET_FACTOR = 1.1  # the start's corner arcs: this much wider than the optimiser's curvature bound
MU_START = 0.1  # Levenberg-Marquardt damping at the start of a round (was 1e-4: from the taut start, whose
# undamped steps are long and rejected, 0.1 saved ~4 state evaluations a plan on the 300 x 300 maps)
MU_DOWN = 2.0  # Levenberg-Marquardt damping: divided by this after an accepted step
MU_UP = 8.0  # and multiplied by this after a rejected one
BAND_ITER = 15  # iterations of the taut start's elastic band (curvature_band)
BAND_TENSION = 0.5  # its tension step: this fraction of the way to the neighbours' midpoint
BAND_MARGIN_M = 0.03  # its clearance target: this much more than the search's (radius + CLEAR_MARGIN_M)
BAND_SKIP_CELLS = 0.1  # the band's distances reach this much past its target (its kernel's skip; cells)
CHECK_REACH_CELLS = 0.1  # the check's sample clearances are capped at radius + this many cells
