"""Closed-loop reaching (paper III-B, properties 3 and 4): the planner steps with the body.

At every step the SENSED motor-sensory state is mapped to its nearest connected neuron, which
becomes the current neuron r of Alg. 2; the competition picks the next neuron; its decoded joint
position is commanded for one step. A perturbation (the arm pushed elsewhere) simply shows up as
another current neuron; a changed goal restarts spreading; a removed goal lets activity decay
below threshold and the arm stops (shared/planning.py ClosedLoop).

The body is reached through two callables so that the same loop drives a Sim in this process or a
sim over Zenoh: ``sense() -> a (23,)`` and ``act(cmd (T, 10)) -> None`` (continue from the
current state).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from shared import arm, features, planning
from shared.config import PlanConf
from shared.planner import ReachPlanner

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]


@dataclass
class LoopEvent:
    step: int
    current: int  # sensed neuron
    next: int | None
    status: str
    hand: np.ndarray  # sensed hand (chest frame) before the step


@dataclass
class LoopTrace:
    events: list[LoopEvent] = field(default_factory=list)

    @property
    def moves(self) -> int:
        return sum(e.next is not None for e in self.events)

    def hands(self) -> np.ndarray:
        return np.array([e.hand for e in self.events])


def step_command(q_now: np.ndarray, q_next: np.ndarray, dt: float) -> np.ndarray:
    """Commands (k+1, 10) moving from q_now to q_next in k steps of dt (k >= 1, as few as the
    velocity limits allow), minimum-jerk in time, at rest at both ends."""
    dq = np.asarray(q_next, np.float64) - np.asarray(q_now, np.float64)
    k = max(1, int(np.ceil(np.max(1.875 * np.abs(dq) / (0.9 * VEL * dt)))))
    tau = np.linspace(0.0, 1.0, k + 1)[:, None]
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / (k * dt)
    return np.hstack([q_now + dq * s, dq * ds])


class ClosedLoopReacher:
    """One closed-loop reach at a time on a ReachPlanner's model."""

    def __init__(self, planner: ReachPlanner, conf: PlanConf, dt: float, accept: float = 12.0):
        self.p, self.conf, self.dt, self.accept = planner, conf, dt, accept
        self.loop = planning.ClosedLoop(planner.graph, conf)

    def set_target(self, target: np.ndarray | None) -> None:
        """A new Cartesian goal (chest frame, m), or None: the goal disappears.

        For closed loop the activity spreads over everything that can reach the goal (within
        plan.max_waves), and the sensed state is read out among those active neurons only: the
        competition map sees the neurons the goal's activity reached (a sensed state that maps
        to a dead-end neighbour would stop the loop; measured on a learned map: stuck after 8 of
        32 steps without this)."""
        from scipy.spatial import cKDTree
        if target is None:
            self.loop.set_goal(None)
            return
        self.loop.set_goal(self.p.goal_of_target(np.asarray(target, np.float64), self.conf))
        self.loop._expected = None
        active = self.loop._front.run_all(self.conf.max_waves)
        self.active = active.astype(np.int64)
        self.active_tree = cKDTree(self.p.model.W[self.active].astype(np.float64)) if active.size else None

    def _current(self, a: np.ndarray, expected: int | None) -> int:
        """The current neuron for the sensed state a (23,): the nearest connected neuron, unless the
        neuron the loop just commanded is nearly as near (within ``accept`` grid steps): then the
        sensation confirms the prediction and that neuron stays current. Without this, decoder
        and tracking error map the sensed state to a neighbour of the commanded neuron and the
        loop can stall (measured: stuck at step 1 on a learned map). A real push lands far away
        and is taken as it is (property 4)."""
        from shared.learn import encode_states
        x = encode_states(self.p.model, a)
        if getattr(self, "active_tree", None) is not None and self.loop._front is not None:
            d_best, k = self.active_tree.query(x)
            r = int(self.active[int(k)])
        else:
            d_best, k = self.p.tree_connected.query(x)
            r = int(self.p.model.connected[int(k)])
        if expected is not None and expected != r and self.loop._wave[expected] >= 0:
            d_exp = float(np.linalg.norm(self.p.model.W[expected].astype(np.float64) - x))
            if d_exp <= d_best + self.accept * float(np.linalg.norm(self.p.model.res)):
                return int(expected)
        return r

    def run(self, sense: Callable[[], np.ndarray], act: Callable[[np.ndarray], None], max_steps: int = 200,
            on_step: Callable[[int, "ClosedLoopReacher"], None] | None = None) -> LoopTrace:
        """Step until the loop stops (arrived, no goal, stuck) or max_steps; ``on_step(k, self)``
        runs before each step (change the goal or push the arm there).

        ``sense()`` returns the measured state a (23,) (its motor part is ignored: the loop knows
        what it commanded); each step commands the next neuron's decoded motor state (q_cmd,
        qd_cmd) one dt later, so the arm moves continuously along the planned bundle and the
        sensed state stays comparable with the babbled ones. When the loop stops, the arm is
        brought to rest at the last commanded position.
        """
        trace = LoopTrace()
        last: np.ndarray | None = None
        expected: int | None = None
        for k in range(max_steps):
            if on_step:
                on_step(k, self)
            a = np.array(sense(), np.float64)
            if last is None or np.max(np.abs(a[features.Q] - last[:5])) > 0.05:
                last = np.concatenate([a[features.Q], a[features.QD]])  # start, or pushed elsewhere
            a[features.MOTOR] = last
            r = self._current(a, expected)
            n = self.loop.step(r)
            expected = n
            trace.events.append(LoopEvent(k, r, n, self.loop.status, arm.head_to_chest(a[features.VISION])))
            if n is None:
                if self.loop.status == "waiting":
                    continue
                break
            nxt = self.p.model.decoded[self.p.row([n])[0], features.MOTOR].astype(np.float64)
            dq = np.clip(nxt[:5] - last[:5], -1.8 * VEL * self.dt, 1.8 * VEL * self.dt)
            nxt[:5] = np.clip(last[:5] + dq, arm.LIMITS[:5, 0], arm.LIMITS[:5, 1])
            nxt[5:] = np.clip(nxt[5:], -1.8 * VEL, 1.8 * VEL)
            act(np.vstack([last, nxt]))
            last = nxt
        if last is not None and np.any(last[5:] != 0):  # come to rest where the plan ended
            stop = np.concatenate([last[:5], np.zeros(5)])
            act(np.vstack([last, stop, stop]))
        return trace
