"""The walkers of a crowd that does not see the robot, stepped once for all the episodes of a trial.

A social force or ORCA crowd with ``sees_robot: false`` moves as it would with no robot at all:
its steps read the walkers' own states, their waypoints and the model's noise (drawn from the
trial's seed), never the robot's. Every algorithm of a trial therefore meets the very same
walkers, step for step; the compiled loop (:mod:`soadwa_cli.sim.episode_loop`) replays them from
one :class:`CrowdTrack` made by the first episode that needs them, extended by later ones that
run longer, instead of stepping the model again in each. The kernel is the loop's own
(``loop_kernel.crowd_steps``, the same calls as ``run_loop``'s crowd phase, tested to the bit),
so a replayed episode is the episode itself. A crowd that sees the robot, or a linear one
(already read from its closed form), is not replayed.
"""

from __future__ import annotations

import numpy as np

from soadwa_cli.sim import loop_parts as lp
from soadwa_cli.sim.crowds import make_crowd_model
from soadwa_cli.sim.world import World


class CrowdReplay:
    """The trial's recorded crowds, one per control period dt; each made when first asked for."""

    def __init__(self, world: World):
        self.world = world
        self._tracks: dict[float, CrowdTrack | None] = {}

    def applies(self) -> bool:
        """Is the world's crowd replayable (reactive, unseeing, with walkers)?"""
        spec = self.world.crowd_spec
        return bool(len(self.world.crowd)) and spec.model in ("social_force", "orca") and not spec.sees_robot

    def track(self, dt: float, lk) -> "CrowdTrack | None":
        """The crowd stepped every `dt`, or None where :meth:`applies` does not (or the model has no
        compiled step)."""
        if dt not in self._tracks:
            self._tracks[dt] = None
            if self.applies():
                model = make_crowd_model(self.world, dt, simulate=False)
                code = lp.crowd_code(model, lk)
                if code in (lk.CROWD_SOCIAL_FORCE, lk.CROWD_ORCA):
                    self._tracks[dt] = CrowdTrack(model, code, dt, lk)
        return self._tracks[dt]


class CrowdTrack:
    """One crowd's states at 0, dt, 2 dt, ... (``pos``, ``vel``: (rows, P, 2); ``jumped``: who
    respawned within each step), recorded up to row ``steps``."""

    def __init__(self, model, code: int, dt: float, lk):
        self.model, self.lk = model, lk
        n = len(model)
        self.arrays = lp.crowd_arrays(model, code, lk, dt, n)  # the model's state, stepped in place
        self.ist = np.zeros(lk.N_IST, np.int64)  # only its noise chunk's first step and length
        self.ist[lk.INOISE_FIRST] = 1  # the first draw is step 1's, as in the loop
        self.pos, self.vel = np.zeros((lp.CHUNK + 1, n, 2)), np.zeros((lp.CHUNK + 1, n, 2))
        self.jumped = np.zeros((lp.CHUNK + 1, n), dtype=bool)
        self.pos[0], self.vel[0] = model.states_at_start()
        self.steps = 0

    def extend(self, last: int) -> None:
        """Record the steps up to `last` (the model's noise drawn in the loop's chunks, in order)."""
        lk, a, ist = self.lk, self.arrays, self.ist
        noisy = a["crowd_i"][2] != 0
        while self.steps < last:
            first = self.steps + 1
            if noisy and first >= ist[lk.INOISE_FIRST] + ist[lk.INOISE_LEN]:
                lp.noise_chunk(self.model, int(ist[lk.INOISE_FIRST] + ist[lk.INOISE_LEN]), a, ist, lk)
            upto = min(last, int(ist[lk.INOISE_FIRST] + ist[lk.INOISE_LEN]) - 1) if noisy else last
            if upto >= len(self.pos):
                rows = max(upto + 1, 2 * len(self.pos))
                self.pos, self.vel, self.jumped = (np.concatenate([x, np.zeros((rows - len(x),) + x.shape[1:], x.dtype)])
                                                   for x in (self.pos, self.vel, self.jumped))
            ro = lp.read_only  # the inputs as the loop hands them over: one compiled signature for both models
            lk.crowd_steps(first, upto, self.pos, self.vel, self.jumped, ro(a["noise"]), int(ist[lk.INOISE_FIRST]),
                           ro(a["crowd_i"]), ro(a["crowd_f"]), *lp.reactive_arguments(a))
            self.steps = upto

    def chunk(self, first: int, max_steps: int, arrays: dict, ist: np.ndarray) -> None:
        """Rows first .. first + CHUNK - 1 (at most to `max_steps`) as the loop's linear chunk
        (``lin_pos``, ``lin_vel``, ``lin_jumped``; ``loop_parts.linear_chunk``)."""
        lk = self.lk
        last = min(first + lp.CHUNK - 1, max_steps)
        self.extend(last)
        arrays["lin_pos"] = self.pos[first:last + 1]
        arrays["lin_vel"] = self.vel[first:last + 1]
        arrays["lin_jumped"] = self.jumped[first:last + 1]
        ist[lk.ICHUNK_FIRST], ist[lk.ICHUNK_LEN] = first, last + 1 - first
