"""A live reach: the closed loop on the map, goal changes and stops from outside, then corrective
submovements; the node logic of the reacher service, with no transport in it.

The body is two callables (shared/planning/closed_loop.py): ``sense() -> a (23,)`` and
``act(cmd (T, 10))`` (continue from where the arm is, one task.dt per row after the first); the
arm is brought to rest by commanding the pose at zero velocity for ``hold_steps`` control steps
(0.5 s, the sim's own settle), one step at a time so that a status goes out at each. In this
process they are a ``SimBody``'s; in the reacher service they stream over Zenoh
(services/reacher/body.py). ``poll()`` returns the newest goal event
from outside, or None: ``Goal(target)`` sets or changes the target, ``Goal(None)`` removes it.

Phases (published through ``status`` at every control step and once at the end):
``moving`` (the main closed-loop move; a changed goal restarts spreading inside the same loop,
property 3), ``stopping`` (the goal was removed: the activity decays), ``settling`` (the main
move's end, held until still), ``correcting`` (submovements on the error seen, shared/planning/corrections.py; a
goal change there starts a new main move from where the arm is), and the end: ``arrived``,
``stopped`` (the goal was removed: the loop's activity decays and the arm comes to rest) or
``failed`` (no path, stuck, out of steps, or the body stopped answering).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from reach.shared.body import arm, features
from reach.shared.config import ClosedLoopConf, CorrectConf, PlanConf
from reach.shared.planning.closed_loop import ClosedLoopReacher
from reach.shared.planning.corrections import Corrector
from reach.shared.planning.reach_planner import ReachPlanner

Status = dict[str, Any]


@dataclass(frozen=True)
class Goal:
    """A goal event: a target (3,) m in the chest frame, or None (remove the goal)."""

    target: np.ndarray | None


class _NewGoal(Exception):
    def __init__(self, goal: Goal) -> None:
        self.goal = goal


@dataclass
class Body:
    sense: Callable[[], np.ndarray]
    act: Callable[[np.ndarray], None]


class LiveReach:
    """Runs reaches one at a time on a model; ``run(target)`` returns the final status."""

    def __init__(self, planner: ReachPlanner, plan: PlanConf, loop: ClosedLoopConf, correct: CorrectConf,
                 dt: float, max_steps: int = 300, hold_steps: int = 10, corrector: Corrector | None = None) -> None:
        """corrector: one already built on planner's model (its tree is shared; see with_conf)."""
        self.p, self.plan_conf, self.loop_conf, self.correct_conf = planner, plan, loop, correct
        self.dt, self.max_steps, self.hold_steps = dt, max_steps, hold_steps
        self.corrector = (corrector.with_conf(correct) if corrector is not None
                          else Corrector(planner.model, correct, dt))
        self.reacher: ClosedLoopReacher | None = None  # the running reach's loop (its goal's activity)

    def with_conf(self, plan: PlanConf, correct: CorrectConf) -> "LiveReach":
        """The same model, read-out and corrector's tree (nothing rebuilt) under a request's
        plan and correction settings."""
        return LiveReach(self.p, plan, self.loop_conf, correct, self.dt, self.max_steps, self.hold_steps,
                         corrector=self.corrector)

    def run(self, target: np.ndarray, body: Body, poll: Callable[[], Goal | None],
            status: Callable[[Status], None]) -> Status:
        """Reach ``target`` (3,) m; goal events from ``poll`` change or stop it. Raises
        goals.Unreachable for a first target no learned hand lies near (a later unreachable one
        ends the reach as ``failed``)."""
        seen: dict[str, Any] = {}

        def sense() -> np.ndarray:
            a = np.asarray(body.sense(), np.float64)
            seen["a"] = a
            return a

        target = np.asarray(target, np.float64)
        step, subs, moves = 0, 0, 0

        def report(phase: str, **extra: Any) -> Status:
            hand = arm.head_to_chest(seen["a"][features.VISION]) if "a" in seen else None
            st = dict(phase=phase, target=None if target is None else target.copy(), step=step,
                      distance_m=None if hand is None or target is None else float(np.linalg.norm(hand - target)),
                      hand=hand, submovements=subs, **{"moves": moves, **extra})
            status(st)
            return st

        def tick(phase: str) -> None:  # one control step outside the competition's loop
            nonlocal step
            step += 1
            report(phase, neuron=None)

        def hold(phase: str) -> Callable[[np.ndarray], None]:
            def rest(q: np.ndarray) -> None:
                row = np.r_[np.asarray(q, np.float64), np.zeros(5)]
                for _ in range(self.hold_steps):
                    body.act(np.vstack([row, row]))
                    sense()
                    tick(phase)
            return rest

        while True:
            reacher = self.reacher = ClosedLoopReacher(self.p, self.plan_conf, self.dt, self.loop_conf)
            reacher.set_target(target)
            removed = {"at": None}

            def on_step(k: int, r: ClosedLoopReacher) -> None:
                nonlocal target, step
                ev, event = poll(), {}
                if ev is not None:
                    if ev.target is None:
                        r.set_target(None)
                        removed["at"], event = k, {"event": "stop"}
                    else:
                        try:
                            r.set_target(ev.target)
                            target, event = np.asarray(ev.target, np.float64), {"event": "goal"}
                        except Exception as e:  # an unreachable new goal: keep the old one, say so
                            event = {"event": "refused", "warning": str(e)}
                if k or event:
                    step += 1 if k else 0
                    # moves so far, before this step's: a status with ``event`` marks where it took effect
                    report("stopping" if removed["at"] is not None else "moving", neuron=r.last_neuron,
                           moves=moves + r.trace.moves, **event)

            trace = reacher.run(sense, body.act, self.max_steps, on_step, rest=hold("settling"))
            moves += trace.moves
            sense()
            if removed["at"] is not None:
                target = None
                return report("stopped", reason=trace.status)
            if trace.status != "arrived":
                return report("failed", reason=trace.status, neuron=reacher.last_neuron)
            try:
                a = seen["a"]
                tr = self.corrector.run(a[features.Q], arm.head_to_chest(a[features.VISION]), target,
                                        self._execute(body, sense, poll, lambda: tick("correcting"),
                                                      hold("correcting")))
                subs += tr.n
                return report("arrived", reason=tr.stopped)
            except _NewGoal as e:
                subs += 1
                if e.goal.target is None:
                    target = None
                    return report("stopped", reason="goal removed while correcting")
                target = np.asarray(e.goal.target, np.float64)

    def _execute(self, body: Body, sense: Callable[[], np.ndarray], poll: Callable[[], Goal | None],
                 tick: Callable[[], Any], rest: Callable[[np.ndarray], None]
                 ) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """A submovement executor for the corrector: one control step at a time, a goal event
        interrupting it (the arm is brought to rest where it is first)."""

        def execute(cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            for i in range(1, len(cmd)):
                ev = poll()
                if ev is not None:
                    rest(cmd[i - 1, :5])
                    raise _NewGoal(ev)
                body.act(cmd[i - 1:i + 1])
                sense()
                tick()
            rest(cmd[-1, :5])
            a = sense()
            return a[features.Q], arm.head_to_chest(a[features.VISION])

        return execute
