"""Corrective submovements: after the main move, the error the robot SEES between its hand and
the target drives small corrections planned from the map alone.

An infant's reach is a main move plus corrective submovements (the paper's closing section asks
for it; issue 12). Here every neuron of the map carries, decoded, a joint configuration and the
hand position the robot saw there (``model.decoded[:, Q]``, ``model.hand``). Around the arm's
current joints q0, how those two vary together over the ``k`` neurons nearest in joint space is a
local forward model ``hand ~ h0 + J (q - q0)``, fitted by least squares: no kinematic model of
the arm, only what babbling left in the map. A correction is the damped least-squares step

    dq = J^T (J J^T + mu^2 I)^-1 e,   e = target - seen hand           (m -> rad)

clipped to ``max_step`` rad per joint and to the joint limits, executed as a minimum-jerk move of
``duration_s`` s; the next correction starts from what the robot then sees (position feedback:
the fit only has to get the direction and rough size right, each submovement shrinks the error by
the fit's relative error). Corrections stop when the seen error is below ``tol_m`` or after
``budget`` submovements, and keep the best pose seen if a step made things worse.

Pure functions and a small class; executing is the caller's (a callable), so the same corrector
runs in the evaluator (one execute per submovement), the planner service and the reacher service
(streamed, step by step).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from reach.shared.body import arm, features
from reach.shared.babbling import oracle
from reach.shared.config import CorrectConf
from reach.shared.learning.model import Model

_LIM = arm.LIMITS[:arm.N_ACTIVE]


def local_jacobian(q_n: np.ndarray, hand_n: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """J (3, 5) m/rad: the least-squares slope of hand_n (k, 3) m on q_n (k, 5) rad around q0 (5,).

    The fit is affine (an offset absorbs the decoder's local bias, which cancels in the slope);
    lstsq's minimum-norm solution keeps joints the neighbours do not vary out of J."""
    X = np.c_[np.asarray(q_n, np.float64) - q0, np.ones(len(q_n))]
    B, *_ = np.linalg.lstsq(X, np.asarray(hand_n, np.float64), rcond=None)
    return B[:5].T


def dls_step(J: np.ndarray, error: np.ndarray, damping: float, max_step: float) -> np.ndarray:
    """dq (5,) rad = J^T (J J^T + damping^2 I)^-1 error, error (3,) m; each joint clipped to
    +-max_step rad (the direction kept: the whole step is scaled)."""
    dq = J.T @ np.linalg.solve(J @ J.T + damping ** 2 * np.eye(3), error)
    big = float(np.max(np.abs(dq)))
    return dq * (max_step / big) if big > max_step else dq


@dataclass
class Submovement:
    """One correction: the seen error before it (m), the joint goal commanded (5,) rad."""

    error_m: float
    q_goal: np.ndarray


@dataclass
class CorrectionTrace:
    """The submovements of one reach and the seen error after the last one (m)."""

    submovements: list[Submovement] = field(default_factory=list)
    final_error_m: float = float("nan")
    stopped: str = "budget"  # "within_tol" | "budget" | "no_progress"

    @property
    def n(self) -> int:
        return len(self.submovements)


class Corrector:
    """Corrective submovements on one model's map (``CorrectConf``: budget, tol_m, k, duration_s,
    damping, max_step)."""

    def __init__(self, model: Model, conf: CorrectConf, dt: float) -> None:
        # the connected neurons' decoded joints (Nc, 5) rad and the hand seen there (Nc, 3) m
        self._fit(model.decoded[:, features.Q], model.hand, conf, dt)

    @classmethod
    def from_samples(cls, q: np.ndarray, hand: np.ndarray, conf: CorrectConf, dt: float) -> "Corrector":
        """A corrector whose local forward models are fitted on joints q (n, 5) rad and hands
        (n, 3) m given directly (a map's neurons are what __init__ gives it)."""
        c = object.__new__(cls)
        c._fit(q, hand, conf, dt)
        return c

    def _fit(self, q: np.ndarray, hand: np.ndarray, conf: CorrectConf, dt: float) -> None:
        self.conf, self.dt = conf, float(dt)
        self._q = np.asarray(q, np.float64)
        self._hand = np.asarray(hand, np.float64)
        self._tree = cKDTree(self._q)

    def with_conf(self, conf: CorrectConf) -> "Corrector":
        """The same map (its tree shared, not rebuilt) under other tunables (a request's budget)."""
        other = object.__new__(Corrector)
        other.conf, other.dt, other._q, other._hand, other._tree = conf, self.dt, self._q, self._hand, self._tree
        return other

    def jacobian(self, q0: np.ndarray) -> np.ndarray:
        """The local forward model's J (3, 5) at joints q0 (5,), from the k nearest neurons."""
        _, rows = self._tree.query(np.asarray(q0, np.float64), k=min(self.conf.k, len(self._q)))
        rows = np.atleast_1d(rows)
        return local_jacobian(self._q[rows], self._hand[rows], q0)

    def next_goal(self, q: np.ndarray, hand: np.ndarray, target: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """The joint goal (5,) rad of the next submovement from seen joints q (5,) and hand (3,) m;
        ``scale`` shortens the step (a backtracking retry)."""
        q = np.asarray(q, np.float64)
        dq = dls_step(self.jacobian(q), np.asarray(target, np.float64) - hand, self.conf.damping, self.conf.max_step)
        return np.clip(q + scale * dq, _LIM[:, 0], _LIM[:, 1])

    def commands(self, q0: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
        """(T, 10) [q, qd] every dt: the minimum-jerk submovement q0 -> q_goal in duration_s s."""
        duration = max(self.dt, round(self.conf.duration_s / self.dt) * self.dt)
        # a sensed pose can sit a hair outside a limit (the servo against a joint stop): the sim
        # refuses commands outside, so the submovement starts from the pose clipped into them, and
        # ends at its goal clipped too (the return to the best pose aims at such a sensed pose: one
        # 1.3e-9 rad past j1's limit ended an E6 run)
        q0 = np.clip(np.asarray(q0, np.float64), _LIM[:, 0], _LIM[:, 1])
        q_goal = np.clip(np.asarray(q_goal, np.float64), _LIM[:, 0], _LIM[:, 1])
        q, qd = oracle.min_jerk(q0, q_goal, duration, self.dt)
        return np.concatenate([q, qd], axis=1)

    def run(self, q: np.ndarray, hand: np.ndarray, target: np.ndarray,
            execute: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]) -> CorrectionTrace:
        """Correct from the seen joints q (5,) rad and hand (3,) m (chest frame) towards target (3,).

        ``execute(cmd (T, 10)) -> (q, hand)`` runs one submovement from where the arm is and
        returns what the robot then sees. A step that leaves the hand farther than before sends the
        arm back to the best pose seen (a submovement too); from there the step is retried at half
        its length, ``backtrack`` times at most, and then the corrections end (``no_progress``)
        with the arm at that pose."""
        c, target = self.conf, np.asarray(target, np.float64)
        q, hand = np.asarray(q, np.float64), np.asarray(hand, np.float64)
        err = float(np.linalg.norm(target - hand))
        trace = CorrectionTrace(final_error_m=err)
        best, scale, halvings = (err, q, hand), 1.0, 0
        while True:
            if err <= c.tol_m:
                trace.stopped = "within_tol"
                break
            if trace.n >= c.budget:
                trace.stopped = "budget"
                break
            q_goal = self.next_goal(q, hand, target, scale)
            trace.submovements.append(Submovement(err, q_goal))
            q, hand = (np.asarray(v, np.float64) for v in execute(self.commands(q, q_goal)))
            err = float(np.linalg.norm(target - hand))
            if err >= best[0]:
                q_back = best[1]
                trace.submovements.append(Submovement(err, q_back))
                q, hand = (np.asarray(v, np.float64) for v in execute(self.commands(q, q_back)))
                err = float(np.linalg.norm(target - hand))
                if halvings >= c.backtrack:
                    trace.stopped = "no_progress"
                    break
                halvings, scale = halvings + 1, scale / 2
                continue
            best = (err, q, hand)
        trace.final_error_m = err
        return trace
