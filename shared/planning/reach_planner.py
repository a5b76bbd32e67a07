"""Reaching with a learned model: start and goal into the map, Alg. 2, the path back out to A.

``ReachPlanner(model)`` prepares the model once (the planning graph, k-d trees over the connected
neurons and their decoded hand positions); ``plan(...)`` then answers a reach:

1. start: joint angles (a resting state a = [q, 0, q, 0, hand(q)]) or a motor-sensory state,
   encoded and mapped to the nearest CONNECTED neuron (DESIGN 7: unconnected ones are dead ends);
2. goal: a Cartesian target (image of completion over the visual subspace, shared/planning/goals.py) or a
   goal state (the paper's single goal neuron);
3. Alg. 2 in the configured mode (shared/planning/core.py);
4. the neuron path decoded to A (``transform(W[r])``): motor commands and predicted sensations.

Execution detail (both modes, documented in the README): a real arm needs a time law, so the
decoded joint path, prefixed by the actual start, is parameterised by arc length and played with a
minimum-jerk time warp whose duration keeps every joint within its velocity limit. The default
mode first smooths the decoded path (Gaussian, sigma = plan.smooth_sigma neurons) with its ends
pinned, because decoder and grid jitter dominate the jerk (DESIGN 7: round trip alone 0.012).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d

from reach.shared.body import arm, features, kinematics, min_jerk
from reach.shared.planning import goals
from reach.shared import planning
from reach.shared.config import PlanConf
from reach.shared.learning.learn import encode_states
from reach.shared.learning.model import Model

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]


@dataclass
class ReachPlan:
    reached: bool
    reason: str
    steps: int
    neurons: np.ndarray  # (L,) fired neurons, start first
    path_states: np.ndarray  # (L, 23) decoded states of the path (the plan as the paper has it)
    path_latent: np.ndarray  # (L, d) the path in A' (unit-ball coordinates)
    planned_q: np.ndarray  # (L or L+1, 5) the joint path the mode commands, one point per neuron
    #                        (start prefix included; default mode: after smoothing)
    commands: np.ndarray  # (T, 10) [q_cmd, qd_cmd] every dt, ready for the sim
    predicted_hand: np.ndarray  # (T, 3) chest frame, the sensation the plan predicts
    start_neuron: int
    goal_neurons: np.ndarray
    mode: str
    timing_ms: dict[str, float] = field(default_factory=dict)
    result: planning.PlanResult | None = None


def rest_state(q: np.ndarray) -> np.ndarray:
    """The motor-sensory state (23,) of the arm resting at joints q (5,): commanded = measured."""
    q = np.asarray(q, np.float64)
    hand = arm.chest_to_head(kinematics.fk_hand(q))
    z = np.zeros(5)
    return features.assemble(q[None], z[None], q[None], z[None], hand[None])[0]


def smooth_path(q: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of a joint path (L, 5) along the path with both ends pinned."""
    if len(q) < 3 or sigma <= 0:
        return q
    s = gaussian_filter1d(q, sigma, axis=0, mode="nearest")
    lam = np.linspace(0.0, 1.0, len(q))[:, None]
    return s + (1 - lam) * (q[0] - s[0]) + lam * (q[-1] - s[-1])


def time_law(q: np.ndarray, dt: float, min_duration: float, vel_margin: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """Play a joint path (L, 5) by arc length with a minimum-jerk time warp.

    Returns u (T,) positions along the path in [0, L-1] (fractional path index) and the commands
    (T, 10) [q, qd] sampled every dt, starting and ending at rest; the duration is the shortest
    multiple of dt >= min_duration that keeps every joint under vel_margin x its velocity limit.
    """
    q = np.asarray(q, np.float64)
    if len(q) == 1:
        q = np.vstack([q, q])
    seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
    s_knots = np.concatenate([[0.0], np.cumsum(seg)])
    total = s_knots[-1]
    idx = np.arange(len(q), dtype=np.float64)

    def sample(T: float) -> tuple[np.ndarray, np.ndarray]:
        n = max(int(np.ceil(T / dt - 1e-9)), 1) + 1
        tau = np.linspace(0.0, 1.0, n)
        s = total * min_jerk.profile_expanded(tau)[0]
        u = np.interp(s, s_knots, idx) if total > 0 else np.zeros(n)
        qs = np.stack([np.interp(u, idx, q[:, j]) for j in range(q.shape[1])], axis=1)
        return u, qs

    # speed scales as 1/T: measure at a fine trial duration, then scale
    T0 = 1.0
    fine = 400
    tau = np.linspace(0, 1, fine + 1)
    s = total * min_jerk.profile_expanded(tau)[0]
    u_f = np.interp(s, s_knots, idx) if total > 0 else np.zeros_like(s)
    q_f = np.stack([np.interp(u_f, idx, q[:, j]) for j in range(q.shape[1])], axis=1)
    peak = np.abs(np.diff(q_f, axis=0)).max(axis=0) * fine / T0  # rad/s at T0
    T = max(min_duration, float(np.max(peak / (vel_margin * VEL))) * T0)
    T = np.ceil(T / dt - 1e-9) * dt
    u, qs = sample(T)
    qd = np.gradient(qs, dt, axis=0)
    qd[0] = qd[-1] = 0.0
    return u, np.hstack([qs, qd])


class ReachPlanner:
    """A model prepared for planning (graph and trees built once)."""

    def __init__(self, model: Model, dt: float = 0.05, min_duration: float = 1.0):
        self.model = model
        self.graph = planning.PlanGraph(model.B)
        self.tree_connected, self.tree_hand = goals.build_trees(model)
        self.dt, self.min_duration = dt, min_duration
        # neurons that can start a movement: connected ones with at least one successor
        from scipy.spatial import cKDTree
        out_deg = np.diff(self.graph.B.indptr)
        self.movers = np.flatnonzero(out_deg > 0).astype(np.int64)
        # the start image lives on the measured joint positions (normalised like the model does)
        lo, hi = model.norm_lo[features.Q], model.norm_hi[features.Q]
        self._q_scale = (lo, np.where(hi > lo, hi - lo, 1.0))
        q_movers = model.decoded[self.row(self.movers)][:, features.Q].astype(np.float64)
        self.tree_movers = cKDTree((q_movers - lo) / self._q_scale[1])

    # -- start and goal -----------------------------------------------------------------------
    def neuron_of_state(self, a: np.ndarray) -> int:
        """The connected neuron nearest the motor-sensory state a (23,)."""
        return goals.state_goal(self.model, encode_states(self.model, np.asarray(a, np.float64)), self.tree_connected)

    def start_neuron(self, joints: np.ndarray | None = None, state: np.ndarray | None = None) -> int:
        """The paper's start: the connected neuron nearest the start state."""
        if (joints is None) == (state is None):
            raise ValueError("start: give joints or state")
        return self.neuron_of_state(rest_state(joints) if joints is not None else state)

    def start_group(self, joints: np.ndarray | None = None, state: np.ndarray | None = None,
                    k: int = 16) -> np.ndarray:
        """Default mode's start: an image of the start over the proprioceptive positions, the k
        neurons whose decoded joint positions are nearest the start's, among those with a
        successor (a neuron without one cannot begin a movement), nearest first.

        Why not the nearest neuron in A': from a start that no babbled trajectory began at (E6's
        held-out starts), the nearest state at rest is a babbled trajectory's end, whose only way
        out is none; the bundles pass through that pose only in motion (measured: 57 of 60
        held-out plans found no path with the nearest neuron, see README)."""
        if (joints is None) == (state is None):
            raise ValueError("start: give joints or state")
        q = np.asarray(joints if joints is not None else np.asarray(state)[features.Q], np.float64)
        lo, span = self._q_scale
        _, rows = self.tree_movers.query((q - lo) / span, k=min(k, len(self.movers)))
        return self.movers[np.atleast_1d(rows)]

    def goal_of_target(self, target: np.ndarray, conf: PlanConf) -> tuple[np.ndarray, np.ndarray]:
        """(idx, seeds) for default mode, (idx, gamma) for faithful; raises goals.Unreachable when
        no learned hand position lies within conf.reach_tolerance of the target."""
        target = np.asarray(target, np.float64)
        d_min, _ = self.tree_hand.query(target)
        if d_min > conf.reach_tolerance:
            raise goals.Unreachable(target, conf.reach_tolerance, float(d_min))
        radius = max(conf.goal_radius, 1.5 * float(d_min))
        if conf.mode == "faithful":
            return goals.target_gamma(self.model, target, radius, self.tree_hand)
        return goals.target_goal(self.model, target, radius, conf.goal_seed_waves, self.tree_hand)

    def row(self, neurons: np.ndarray) -> np.ndarray:
        """Rows of model.connected / decoded / hand for connected neuron indices."""
        return np.searchsorted(self.model.connected, np.asarray(neurons, np.int64))

    # -- planning -----------------------------------------------------------------------------
    def plan(self, conf: PlanConf, target: np.ndarray | None = None, goal_state: np.ndarray | None = None,
             start_joints: np.ndarray | None = None, start_state: np.ndarray | None = None,
             record: bool = False) -> ReachPlan:
        t0 = time.perf_counter()
        if conf.mode == "faithful":
            r0 = self.start_neuron(start_joints, start_state)
        else:
            r0 = self.start_group(start_joints, start_state, conf.start_group * conf.start_fallback)
        if target is not None:
            gidx, gval = self.goal_of_target(np.asarray(target, np.float64), conf)
        elif goal_state is not None:
            gidx = np.array([self.neuron_of_state(goal_state)])
            gval = np.zeros(1, np.int64) if conf.mode == "default" else np.ones(1)
        else:
            raise ValueError("goal: give a target or a state")
        t1 = time.perf_counter()
        if conf.mode == "faithful":
            res = planning.plan(self.graph, r0, gidx, conf, gamma=gval, record=record)
        else:
            res = planning.plan(self.graph, r0, gidx, conf, seeds=gval, record=record)
            if res.reason == "no_path" and target is not None and conf.goal_radius < conf.reach_tolerance:
                # widen the image of completion to everything within reach_tolerance, graded at the
                # same waves per metre (E6 off-arc goals: 11 of 60 had no path from the 1 cm group)
                wide = dataclasses.replace(conf, goal_radius=conf.reach_tolerance, goal_seed_waves=int(round(
                    conf.goal_seed_waves * conf.reach_tolerance / conf.goal_radius)))
                gidx, gval = self.goal_of_target(np.asarray(target, np.float64), wide)
                res = planning.plan(self.graph, r0, gidx, wide, seeds=gval, record=record)
        t2 = time.perf_counter()
        r0 = int(res.neurons[0])
        rows = self.row(res.neurons)
        states = self.model.decoded[rows].astype(np.float64)
        q_path = states[:, features.CMD_Q]
        if start_joints is not None:
            q_path = np.vstack([np.asarray(start_joints, np.float64)[None], q_path])
        elif start_state is not None:
            q_path = np.vstack([np.asarray(start_state, np.float64)[None, features.Q], q_path])
        q_exec = smooth_path(q_path, conf.smooth_sigma) if (conf.smooth and conf.mode == "default") else q_path
        q_exec = np.clip(q_exec, arm.LIMITS[:5, 0], arm.LIMITS[:5, 1])
        u, cmd = time_law(q_exec, self.dt, self.min_duration)
        # predicted sensation along the same time law (the start prefix maps to the first neuron)
        hand_path = self.model.hand[rows].astype(np.float64)
        if q_path.shape[0] == len(rows) + 1:
            hand_path = np.vstack([hand_path[:1], hand_path])
        k = np.arange(len(hand_path), dtype=np.float64)
        pred = np.stack([np.interp(u, k, hand_path[:, j]) for j in range(3)], axis=1)
        t3 = time.perf_counter()
        return ReachPlan(res.reached, res.reason, res.steps, res.neurons, states,
                         self.model.W[res.neurons, 1:].astype(np.float64), q_exec, cmd, pred, r0, gidx, conf.mode,
                         dict(goal=1e3 * (t1 - t0), plan=1e3 * (t2 - t1), decode=1e3 * (t3 - t2),
                              total=1e3 * (t3 - t0)), res)
