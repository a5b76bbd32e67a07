"""The closed loop on the map (paper III-B, properties 3 and 4): default mode one step at a time.

The planner steps on the sensed current neuron instead of a planned start, so a goal that
changes restarts spreading, a goal that disappears lets the activity decay below threshold, and
a perturbation is just another current neuron. The body around it is
shared/planning/closed_loop.py (ClosedLoopReacher).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from reach.shared.config import PlanConf
from reach.shared.planning.competition import choose
from reach.shared.planning.graph import PlanGraph, as_graph
from reach.shared.planning.images import GoalImage
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.sparse import EMPTY, I64, as_idx
from reach.shared.planning.wavefront import Wavefront


class ClosedLoop:
    """Plan and execute one step at a time on the sensed current neuron (default mode).

    set_goal(goal) starts a new wavefront from the goal group (GoalImage: neurons (k,), seed
    waves (k,)); the refractory set is cleared. set_goal(None) removes the goal: gamma = 0 and
    the activity decays by a factor q per step, q = theta ** (1 / release_steps),
    theta = 0.5 / (max_waves + 1) (half a wave quantum: below every live beta), so the loop
    follows the fading gradient for at most ``release_steps`` - 1 more moves and then stops (the
    paper's "cease seeking a goal when the signal drops below threshold").

    step(current) takes the sensed current neuron and returns the next neuron, or None
    (``status`` says why: "no_goal", "waiting" (spreading has not reached current yet: property 1),
    "arrived", "no_path", "max_waves", "stuck"). A perturbation is just a ``current`` other than the
    neuron returned last: the refractory set is then cleared (it exists to stop cycles along one
    uninterrupted descent, and would otherwise block the way back over neurons fired before the
    push), spreading resumes if current lies beyond the wavefront, and the walk continues from
    there along the best available path (property 4).

    waves_per_step: None spreads to the current neuron at once (planning is fast next to motion);
    an integer runs at most that many waves per call, the neural-time picture of property 1.

    Read-only views for the body around it: ``has_goal``, ``releasing``, ``wave_of(idx)``,
    ``beta(idx)``; ``active_neurons(max_hops)`` spreads to completion first. The loop owns its
    Scratch (one loop per reach; loops on one graph do not share state).
    """

    def __init__(self, B: PlanGraph | sp.spmatrix, conf: PlanConf, *, release_steps: int = 3,
                 waves_per_step: int | None = None) -> None:
        if release_steps < 1:
            raise ValueError("release_steps must be >= 1")
        self.g = as_graph(B)
        self.conf = conf
        self.waves_per_step = waves_per_step
        self.theta = 0.5 / (conf.max_waves + 1.0)
        self._q = self.theta ** (1.0 / release_steps)
        self._release_steps = release_steps
        self._scratch = Scratch(self.g.n)
        self._fired_list: list[int] = []
        self._front: Wavefront | None = None
        self._goal_key: bytes | None = None
        self._goal_set: set[int] = set()
        self._gain = 1.0
        self._release_left = -1  # -1: a goal is present; k >= 0: steps left before activity is gone
        self._expected: int | None = None
        self.status = "no_goal"

    # -- read-only views -------------------------------------------------------------------------
    @property
    def has_goal(self) -> bool:
        """Whether spreading activity is present (a goal, or one being released)."""
        return self._front is not None

    @property
    def releasing(self) -> bool:
        """Whether the goal was removed and the activity is decaying (set_goal(None))."""
        return self._release_left >= 0

    def wave_of(self, idx: int | np.ndarray) -> np.ndarray:
        """The arrival wave of neurons idx (k,) int32 (-1: not active, or no goal); an int for an
        int."""
        if np.ndim(idx) == 0:
            return int(self._scratch.wave[int(idx)])
        return self._scratch.wave[as_idx(idx)].copy()

    def active_neurons(self, max_hops: int) -> np.ndarray:
        """Spread the current goal's wavefront until exhausted or wave ``max_hops``; the active
        neurons, sorted (m,) int64 (empty without a goal)."""
        if self._front is None:
            return EMPTY
        return self._front.run_all(max_hops).astype(I64)

    # -- goal -----------------------------------------------------------------------------------
    def set_goal(self, goal: GoalImage | None) -> None:
        """A new goal group (recomputes spreading, clears refractoriness) or None (releases)."""
        if goal is None:
            if self._front is not None and self._release_left < 0:
                self._release_left = self._release_steps
            return
        if goal.seed_waves is None:
            raise ValueError("the closed loop needs the goal's seed waves (default mode)")
        idx, seeds = goal.neurons, goal.seed_waves
        key = idx.tobytes() + b"|" + seeds.tobytes()
        if key == self._goal_key and self._front is not None and self._release_left < 0:
            return  # the same goal: keep the spreading state
        self._drop()
        # on the whole map: the loop reads and fires neurons by their indices step by step
        self._front = Wavefront(self.g, idx, seeds, self.conf.max_waves, self._scratch, compact=False)
        self._goal_key, self._goal_set = key, set(idx.tolist())
        self.status = "waiting"

    def _drop(self) -> None:
        if self._front is not None:
            self._front.reset()
        self._front, self._goal_key, self._goal_set = None, None, set()
        self._clear_fired()
        self._gain, self._release_left, self._expected = 1.0, -1, None

    def _clear_fired(self) -> None:
        if self._fired_list:
            self._scratch.fired[np.asarray(self._fired_list, I64)] = False
        self._fired_list = []

    # -- activity ---------------------------------------------------------------------------------
    def beta(self, idx: np.ndarray) -> np.ndarray:
        """Current beta of neurons idx (k,) (0 without a goal)."""
        idx = as_idx(idx)
        if self._front is None:
            return np.zeros(idx.size)
        return self._gain * self._front.beta(idx)

    # -- one step -------------------------------------------------------------------------------
    def step(self, current: int) -> int | None:
        """The next neuron from the sensed ``current``, or None (see ``status``)."""
        current = int(current)
        fired, wave = self._scratch.fired, self._scratch.wave
        if self._front is None:
            self.status = "no_goal"
            return None
        if self._release_left >= 0:  # no goal: gamma = 0, activity decays below threshold
            if self._release_left == 0:
                self._drop()
                self.status = "no_goal"
                return None
            self._release_left -= 1
            self._gain *= self._q
        elif wave[current] < 0:  # spreading has not reached current: do not move yet
            st = self._front.run_until(current, self.waves_per_step)
            if st != "reached":
                self.status = st
                return None
        if self._expected is not None and current != self._expected:
            self._clear_fired()  # perturbation: start a new uninterrupted descent from current
        if not fired[current]:
            fired[current] = True
            self._fired_list.append(current)
        n, b_n = choose(self.g, current, self.beta, fired, self.conf.lam, self.theta)
        # a removed goal is not arrived at: while its activity fades the loop only follows it down
        if current in self._goal_set and self._release_left < 0 and (n < 0 or b_n <= float(self.beta(current)[0])):
            self.status, self._expected = "arrived", None
            return None
        if n < 0:
            self.status, self._expected = ("no_goal" if self._release_left >= 0 else "stuck"), None
            return None
        self.status, self._expected = "moving", n
        return n
