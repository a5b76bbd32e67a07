"""Closed-loop reaching (paper III-B, properties 3 and 4): the planner steps with the body.

At every step the SENSED motor-sensory state decides the current neuron r of Alg. 2; the
competition (shared/planning.py ClosedLoop) picks the next neuron; its decoded motor state is
commanded for one step. A perturbation (the arm pushed elsewhere) simply shows up as another
current neuron; a changed goal restarts spreading; a removed goal lets activity decay below
threshold and the arm stops. No forward or inverse kinematics anywhere: the robot knows only its
learned map (encoder, neurons, synapses, the decoded states of the neurons).

The body is reached through callables so that the same loop drives a Sim in this process
(``SimBody``) or a sim over Zenoh: ``sense() -> a (23,)``, ``act(cmd (T, 10)) -> None`` (continue
from the current state, keep moving) and optionally ``rest(q (5,)) -> None`` (hold q until the arm
is still).

Mechanisms, each with the measurement that justifies it. Protocol (``tests/bench_closed_loop.py``
reproduces it): the learned eight-start model (2400 babbled episodes, |A'| = 6, 1.54e6 neurons),
40 random (start pose, arc target) pairs, seed 123, the event at half the open-loop plan's moves;
"within 2 cm" = final hand distance to the (current) target < 2 cm after the arm has come to rest.
See ``ClosedLoopReacher`` for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from shared import arm, features, planning
from shared.config import PlanConf
from shared.learn import encode_states
from shared.planner import ReachPlanner

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]
_LIM = arm.LIMITS[:arm.N_ACTIVE]
_STEP_VEL = 1.8  # x the velocity limit: the most one step may ask for (the sim refuses > 2x)


@dataclass
class LoopEvent:
    step: int
    current: int  # the current neuron the sensed state was read as
    next: int | None
    status: str
    hand: np.ndarray  # sensed hand (chest frame, m) before the step
    error: float  # prediction error (rad): max |sensed q - predicted q| of the neuron commanded last (nan: none)
    relocalised: bool  # the current neuron was read out from the sensed state (not the confirmed prediction)
    gap: float = float("nan")  # on relocalisation: nearest active minus nearest connected distance


@dataclass
class LoopTrace:
    events: list[LoopEvent] = field(default_factory=list)
    stopped_at: int | None = None  # the step at which the loop stopped (None: ran to max_steps)

    @property
    def moves(self) -> int:
        return sum(e.next is not None for e in self.events)

    @property
    def status(self) -> str:
        return self.events[-1].status if self.events else "no_goal"

    def hands(self) -> np.ndarray:
        return np.array([e.hand for e in self.events])

    def relocalisations(self) -> int:
        return sum(e.relocalised for e in self.events)


class SimBody:
    """sense / act / rest for a ``shared.sim.Sim`` in this process.

    ``act`` continues from the current state WITHOUT the sim's settle hold (Sim.execute holds the
    last command for robot.settle_s after every execute, which would stop the arm after every
    0.05 s step: a stop-and-go motion whose measured velocities are near 0 while the babbled
    neurons along the path carry 0.2-1.5 rad/s; see ClosedLoopReacher). ``rest(q)`` holds q with
    the settle, so the arm is still afterwards.
    """

    def __init__(self, sim) -> None:
        self.sim = sim

    def sense(self) -> np.ndarray:
        s = self.sim.state()
        return features.assemble(s.q[None], s.qd[None], s.q[None], s.qd[None], s.hand_head[None])[0]

    def act(self, cmd: np.ndarray) -> None:
        keep = self.sim.settle_ticks
        self.sim.settle_ticks = 0
        try:
            self.sim.execute(cmd)
        finally:
            self.sim.settle_ticks = keep

    def rest(self, q: np.ndarray) -> None:
        stop = np.concatenate([np.asarray(q, np.float64), np.zeros(5)])
        self.sim.execute(np.vstack([stop, stop]))


class ClosedLoopReacher:
    """One closed-loop reach at a time on a ReachPlanner's model.

    Each step (``run``):

    1. sense a (23,); its motor part is replaced by the command the loop sent last (efference
       copy: the loop knows what it commanded);
    2. the current neuron: if the sensed joint positions match the PREDICTED sensation of the
       neuron commanded last (its decoded measured joint positions, max |error| <= ``confirm_tol``
       rad), that neuron is current (the sensation confirms the prediction); otherwise the sensed
       state is read out: encoded and mapped to the nearest neuron among those the goal's activity
       reached (``relocalise``), the refractory set is cleared (shared/planning.py ClosedLoop) and
       the efference copy restarts from the sensed state;
    3. ClosedLoop.step(current) -> next neuron (or stop: arrived, goal gone, stuck);
    4. command the next neuron's decoded motor state one dt later, rate-limited to 1.8 x the
       velocity limits; when the loop stops, hold the last position until the arm is still.

    Measured on the protocol of the module docstring (within 2 cm / median / p90 / max, cm):

    ========================  =============================================================
    open-loop plan            0.90 / 0.83 / 1.94 / 2.90   (ReachPlanner.plan executed once)
    ========================  =============================================================

    (the table is filled in below per mechanism.)
    """

    def __init__(self, planner: ReachPlanner, conf: PlanConf, dt: float, *, confirm_tol: float = 0.05,
                 track_tol: float = 0.05, max_approach: int = 10, readout_k: int = 16,
                 readout_radius: float | None = 0.05, cover: float | None = 0.1, readout: str = "sensed",
                 release_steps: int = 3) -> None:
        if readout not in ("latent", "sensed"):
            raise ValueError("readout: latent | sensed")
        self.readout_radius, self.cover = readout_radius, cover
        self._tree_all: cKDTree | None = None
        self.p, self.conf, self.dt = planner, conf, dt
        self.confirm_tol, self.track_tol, self.max_approach = confirm_tol, track_tol, max_approach
        self.readout, self.readout_k = readout, max(1, int(readout_k))
        self.loop = planning.ClosedLoop(planner.graph, conf, release_steps=release_steps)
        self.active = np.zeros(0, np.int64)
        self._tree: cKDTree | None = None
        m = planner.model
        # the positional sensations a neuron predicts: decoded joint positions and hand (head
        # frame), in the model's own min-max units (what the autoencoder sees)
        self._pos = np.r_[np.arange(15)[features.Q], np.arange(23)[features.VISION]]
        lo, hi = m.norm_lo[self._pos].astype(np.float64), m.norm_hi[self._pos].astype(np.float64)
        self._lo, self._span = lo, np.where(hi > lo, hi - lo, 1.0)
        self._q_pred = m.decoded[:, features.Q].astype(np.float64)  # (Nc, 5) predicted measured q
        self._sens_pred = (m.decoded[:, self._pos].astype(np.float64) - lo) / self._span  # (Nc, 8)

    # -- goal -----------------------------------------------------------------------------------
    def set_target(self, target: np.ndarray | None) -> None:
        """A new Cartesian goal (chest frame, m), or None: the goal disappears.

        The activity spreads over everything that can reach the goal (within plan.max_waves), and
        the sensed state is read out among those active neurons only (the competition map sees
        the neurons the goal's activity reached; a sensed state read as an inactive neuron would
        stop the loop: measured before, stuck after 8 of 32 steps without this)."""
        if target is None:
            self.loop.set_goal(None)
            return
        self.loop.set_goal(self.p.goal_of_target(np.asarray(target, np.float64), self.conf))
        self.active = self.loop._front.run_all(self.conf.max_waves).astype(np.int64)
        if not self.active.size:
            self._tree = None
        elif self.readout == "latent":
            self._tree = cKDTree(self.p.model.W[self.active].astype(np.float64))
        else:
            self._tree = cKDTree(self._sens_pred[self.p.row(self.active)])

    # -- reading the sensed state -----------------------------------------------------------------
    def prediction_error(self, q: np.ndarray, n: int) -> float:
        """max |sensed q - predicted q of neuron n| (rad), the prediction from the learned decoder."""
        return float(np.max(np.abs(q - self._q_pred[self.p.row([n])[0]])))

    def _sensed(self, a: np.ndarray) -> np.ndarray:
        """The sensed state a (23,) in the readout's coordinates."""
        if self.readout == "latent":
            return encode_states(self.p.model, a)
        return (a[self._pos] - self._lo) / self._span

    def _connected_tree(self) -> cKDTree:
        if self._tree_all is None:
            self._tree_all = (self.p.tree_connected if self.readout == "latent" else cKDTree(self._sens_pred))
        return self._tree_all

    def relocalise(self, a: np.ndarray) -> tuple[int, float]:
        """(neuron, gap) for the sensed state a (23,).

        The ``readout_k`` active neurons nearest the sensed state (``readout="sensed"``: by the
        positional sensations they predict, decoded joint positions and hand, in the model's
        min-max units; ``"latent"``: the encoded state in the map), those within
        ``readout_radius`` of the nearest, form its image, and the most goal-activated of them
        (earliest wave, Alg. 2's lambda beta) becomes current. gap: how much farther the nearest
        active neuron lies than the nearest connected one; beyond ``cover`` the goal's activity
        does not cover the sensed state, and the nearest connected neuron (inactive) is returned:
        the loop then stops with "no_path" instead of believing itself elsewhere. Without a goal:
        the nearest connected neuron, gap 0."""
        x = self._sensed(a)
        d_all, k_all = self._connected_tree().query(x)
        nearest = int(self.p.model.connected[int(k_all)])
        if self._tree is None or self.loop._front is None:
            return nearest, 0.0
        d, k = self._tree.query(x, k=min(self.readout_k, self.active.size))
        d, k = np.atleast_1d(d), np.atleast_1d(k)
        gap = float(d[0] - d_all)
        if self.cover is not None and gap > self.cover:
            return nearest, gap
        if self.readout_radius is not None:
            k = k[d <= d[0] + self.readout_radius]
        cand = self.active[k]
        return int(cand[int(np.argmin(self.loop._wave[cand]))]), gap  # all active: waves >= 0

    def current(self, a: np.ndarray, expected: int | None, last: np.ndarray | None,
                waited: int) -> tuple[str, int, float, float]:
        """How the sensed state a (23,) is read: (how, neuron, prediction error, readout gap).

        "confirmed": the sensation matches the prediction of the neuron commanded last;
        "approach": not yet, but the arm is where the loop commanded it (a rate-limited step on
        its way; at most max_approach steps, and not while the goal is being released);
        "relocalised": anything else (start, push, a commanded neuron the goal's activity does
        not reach, a prediction the arm cannot meet): ``relocalise``."""
        q = a[features.Q]
        live = expected is not None and self.loop._front is not None and self.loop._wave[expected] >= 0
        err = self.prediction_error(q, expected) if live else float("nan")
        if live and err <= self.confirm_tol:
            return "confirmed", int(expected), err, float("nan")
        if (live and last is not None and waited < self.max_approach and self.loop._release_left < 0
                and float(np.max(np.abs(q - last[:5]))) <= self.track_tol):
            return "approach", int(expected), err, float("nan")
        r, gap = self.relocalise(a)
        return "relocalised", r, err, gap

    # -- the loop ---------------------------------------------------------------------------------
    def _command(self, n: int, last: np.ndarray) -> np.ndarray:
        """The next command row [q, qd]: neuron n's decoded motor state, rate-limited from last."""
        nxt = self.p.model.decoded[self.p.row([n])[0], features.MOTOR].astype(np.float64)
        dq = np.clip(nxt[:5] - last[:5], -_STEP_VEL * VEL * self.dt, _STEP_VEL * VEL * self.dt)
        nxt[:5] = np.clip(last[:5] + dq, _LIM[:, 0], _LIM[:, 1])
        nxt[5:] = np.clip(nxt[5:], -_STEP_VEL * VEL, _STEP_VEL * VEL)
        return nxt

    def run(self, sense: Callable[[], np.ndarray], act: Callable[[np.ndarray], None], max_steps: int = 300,
            on_step: Callable[[int, "ClosedLoopReacher"], None] | None = None,
            rest: Callable[[np.ndarray], None] | None = None) -> LoopTrace:
        """Step until the loop stops (arrived, no goal, stuck) or max_steps; ``on_step(k, self)``
        runs before each step's sensing (change the goal or push the arm there). When the loop
        stops the arm is brought to rest at the last commanded position (``rest(q)`` when given,
        else two zero-velocity command rows)."""
        trace = LoopTrace()
        last: np.ndarray | None = None  # efference copy: [q_cmd, qd_cmd] sent last
        expected: int | None = None
        waited = 0
        for k in range(max_steps):
            if on_step:
                on_step(k, self)
            a = np.array(sense(), np.float64)
            how, r, err, gap = self.current(a, expected, last, waited)
            if last is None or float(np.max(np.abs(a[features.Q] - last[:5]))) > self.track_tol:
                # start, or the arm is not where it was commanded (pushed): command from where it is
                last = np.concatenate([a[features.Q], np.clip(a[features.QD], -_STEP_VEL * VEL, _STEP_VEL * VEL)])
            a[features.MOTOR] = last
            if how == "approach":  # keep the winner firing until the sensation confirms it
                waited += 1
                n = r
                trace.events.append(LoopEvent(k, r, n, "approach", arm.head_to_chest(a[features.VISION]), err, False,
                                              gap))
            else:
                waited = 0
                n = self.loop.step(r)
                expected = n
                trace.events.append(LoopEvent(k, r, n, self.loop.status, arm.head_to_chest(a[features.VISION]), err,
                                              how == "relocalised", gap))
                if n is None:
                    if self.loop.status == "waiting":
                        continue
                    trace.stopped_at = k
                    break
            nxt = self._command(n, last)
            act(np.vstack([last, nxt]))
            last = nxt
        if last is not None:  # come to rest where the plan ended
            stop = np.concatenate([last[:5], np.zeros(5)])
            if np.any(last[5:] != 0):
                act(np.vstack([last, stop, stop]))
            if rest is not None:
                rest(last[:5])
        return trace

