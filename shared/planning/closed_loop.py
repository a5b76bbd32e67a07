"""Closed-loop reaching (paper III-B, properties 3 and 4): the planner steps with the body.

At every step the SENSED state decides the current neuron r of Alg. 2; the competition
(shared/planning/core.py ClosedLoop) picks the next neuron; its decoded motor state is commanded for
one step. A perturbation (the arm pushed elsewhere) shows up as another current neuron; a changed
goal restarts spreading; a removed goal lets activity decay below threshold and the arm stops. No
forward or inverse kinematics anywhere: the robot knows only its learned map (encoder, neurons,
synapses, and what each neuron's decoded state predicts it will sense).

The body is reached through callables so that the same loop drives a Sim in this process
(``SimBody``) or a sim over Zenoh: ``sense() -> a (23,)``, ``act(cmd (T, 10)) -> None`` (continue
from the current state, keep moving) and optionally ``rest(q (5,)) -> None`` (hold q until the arm
is still).

Every mechanism in ``ClosedLoopReacher`` comes with the measurement that justifies it
(benchmarks/bench_closed_loop.py reproduces them; tests/test_properties_learned.py asserts the
properties on a small learned map).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from reach.shared.body import arm, features
from reach.shared import planning
from reach.shared.config import PlanConf
from reach.shared.learning.learn import encode_states
from reach.shared.planning.reach_planner import ReachPlanner

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]
_LIM = arm.LIMITS[:arm.N_ACTIVE]
_STEP_VEL = 1.8  # x the velocity limit: the most one step may ask for (the sim refuses > 2x)


@dataclass
class LoopEvent:
    step: int
    current: int  # the current neuron the sensed state was read as
    next: int | None
    status: str  # ClosedLoop's status after the step, or "approach" / "reenter"
    hand: np.ndarray  # sensed hand (chest frame, m) before the step
    error: float  # prediction error (rad): max |sensed q - predicted q| of the neuron commanded last (nan: none)
    relocalised: bool  # the current neuron was read out from the sensed state (not the confirmed prediction)
    gap: float = float("nan")  # on relocalisation: nearest active minus nearest connected distance


@dataclass
class LoopTrace:
    """The events of one run. ``moves``: steps that sent a command (competition moves and the
    approach / re-entry steps that keep commanding a neuron); ``status``: the last event's."""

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
    the settle, so the arm is still afterwards (the hand moves < 0.3 mm over a further 1 s hold;
    in about 1 of 40 reaches the forearm roll J4 is left in a period-2 velocity chatter of
    ~1.4 rad/s that does not move it: its force-limited velocity servo in the robot model, not
    this loop). ``act`` zeroes the Sim's ``settle_ticks`` for the call and restores it.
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
       copy: the loop knows what it commanded). If the arm is not where it was commanded
       (any joint farther than ``track_tol`` + the last step's size from the command: a push),
       commands restart from the sensed pose.
    2. Read the current neuron. CONFIRM: if the sensed joint positions match what the neuron
       commanded last predicts (its decoded measured q, max |error| <= ``confirm_tol`` rad), that
       neuron is current. APPROACH: if not yet, but the arm is tracking the command (a
       rate-limited step still on its way), keep commanding that neuron (at most
       ``max_approach`` steps; not while the goal is being released). Otherwise RELOCALISE:
       the ``readout_k`` active neurons (those the goal's activity reaches) whose predicted
       positional sensations (decoded joint positions and hand, in the model's min-max units)
       lie nearest the sensed ones, within ``readout_radius`` of the nearest, form the sensed
       state's image, and the most goal-activated of them (earliest wave) becomes current; the
       refractory set is cleared (shared/planning/core.py ClosedLoop). RE-ENTER: when even the nearest
       active neuron is ``cover`` farther than the nearest connected one (the goal's activity does
       not cover where the arm is), that neuron is commanded (approached, up to ``max_reentry``
       steps) until the sensation confirms it, and only then does the competition run from it.
    3. ClosedLoop.step(current) -> the next neuron, or a stop (arrived, goal gone, no path, stuck).
    4. Command the next neuron's decoded motor state one dt later, rate-limited to 1.8 x the
       velocity limits (the sim refuses 2 x). When the loop stops, hold the last position.

    Measured (benchmarks/bench_closed_loop.py; learned eight-start model, 2400 babbled episodes,
    |A'| = 6, 1.54e6 neurons; 100 random (start pose, arc target) pairs, the event half-way;
    within 2 cm / median / max of the final hand distance, cm; every run arrived unless said):

      open-loop plan (ReachPlanner.plan)    0.83 / 0.99 / 3.12
      plain closed loop                     0.89 / 0.98 / 2.57
      goal switched half-way (new goal)     0.89 / 0.86 / 5.45; all nearer the new goal, d_old / d_new >= 6.4
        open loop replanned once instead    0.90 / 0.94 / 2.74
      pushed half-way (another start pose)  0.94 / 0.64 / 2.75
        open loop from the pushed pose      0.90 / 0.76 / 2.57
      goal removed half-way                 <= 2 moves after the removal (release_steps - 1) in
                                            100/100, stopped within 3 steps, hand travel after the
                                            removal median 4.3, max 8.1 cm (the arm was moving)
      one step                              8.9 ms median (sense, read-out, competition, sim step)
    The version before these mechanisms (latent read-out with a hysteresis of 12 grid steps, every
    step through Sim.execute with its settle hold), same pairs: plain 98/100 arrived (2 wandered
    until 300 steps, 55 cm off), switch 98/100 (max 22.7 cm), push max 6.1 cm.

    Ablations, one mechanism off each (40 pairs of the same protocol; also on a small map, 240
    episodes, 600 autoencoder updates, test RMSE 0.065: the fixture of test_properties_learned):
      no CONFIRM / APPROACH (relocalise every step): 17-22 relocalisations per reach instead of
        1-2; big map: plain 39/40 arrived (one wandered, 37 cm), push 39/40 (55 cm); small map:
        switch max 9.6 cm instead of 3.5.
      no APPROACH alone: little on the big map (plain max 3.05 instead of 2.51 cm); small map
        switch max 5.8 instead of 3.5 cm. It also carries RE-ENTER, which needs it.
      latent read-out (the encoded sensed state, nearest in A') instead of predicted positions:
        big map switch 0.80 within 2 cm, max 23.4 cm (instead of 0.90 / 5.45); small map switch
        max 13.4, push max 10.0 cm. The encoder reads a moving arm's state into other bundles:
        velocities and the commanded part differ from the babbled ones (measured on a plain run:
        the sensed state read as a neuron 27 cm away in decoded hand while the neuron commanded
        last predicted the joints to 0.008 rad and the hand to 0.6 cm).
      readout_k = 1 (the nearest neuron, no image competing by goal activity): paths about twice
        as long (big map moves median 56 instead of 29; small map 42 -> 48 plain, 38 -> 62 after a
        push), big map within 2 cm 0.85 instead of 0.90.
      RE-ENTER off (``uncovered="take"``: believe the nearest active neuron is where the arm is):
        same on the big map (the gap never exceeded 0.10 there: cover 0.15 never binds); small
        map switch max 30.5 cm (the arm read as already at the new goal, 30 cm away);
        ``uncovered="stop"`` (Alg. 2's no path): small map plain 30/40, switch 11/40 arrived.
      stop-and-go body (act = Sim.execute, which holds every 0.05 s step for robot.settle_s =
        0.5 s): the same accuracy, but a reach takes 11 x longer (26 steps: 14 s instead of 1.3 s)
        and the sensed velocities are near 0 while the babbled neurons carry 0.2-1.5 rad/s.
      Tolerances: the babbled arm tracks its commands within 0.008 rad (max |q - q_cmd| over the
        2400 episodes); along unperturbed runs the prediction error is 0.003 rad median; pushes
        to another start pose move a joint by >= 0.18 rad: confirm_tol = track_tol = 0.05 rad.

    Known floor: arrival is declared on the map (a goal neuron with no successor of higher beta);
    the remaining error is the decoder's (a goal neuron's decoded hand vs where its decoded
    joints put the hand), as for the open-loop plan.
    """

    def __init__(self, planner: ReachPlanner, conf: PlanConf, dt: float, *, confirm_tol: float = 0.05,
                 track_tol: float = 0.05, max_approach: int = 10, readout: str = "sensed", readout_k: int = 16,
                 readout_radius: float | None = 0.05, cover: float = 0.15, uncovered: str = "reenter",
                 max_reentry: int = 40, release_steps: int = 3) -> None:
        if readout not in ("latent", "sensed"):
            raise ValueError("readout: latent | sensed")
        if uncovered not in ("reenter", "stop", "take"):
            raise ValueError("uncovered: reenter | stop | take")
        self.p, self.conf, self.dt = planner, conf, dt
        self.confirm_tol, self.track_tol, self.max_approach = confirm_tol, track_tol, max_approach
        self.readout, self.readout_k, self.readout_radius = readout, max(1, int(readout_k)), readout_radius
        self.cover, self.uncovered, self.max_reentry = cover, uncovered, max_reentry
        self.loop = planning.ClosedLoop(planner.graph, conf, release_steps=release_steps)
        self.active = np.zeros(0, np.int64)
        self._tree: cKDTree | None = None  # over the active neurons, in readout coordinates
        self._tree_all: cKDTree | None = None  # over all connected neurons (built on first use)
        m = planner.model
        # The positional sensations a neuron predicts: its decoded joint positions and hand (head
        # frame), in the model's own min-max units (the autoencoder's input scale).
        self._pos = np.r_[np.arange(features.DIM)[features.Q], np.arange(features.DIM)[features.VISION]]
        lo, hi = m.norm_lo[self._pos].astype(np.float64), m.norm_hi[self._pos].astype(np.float64)
        self._lo, self._span = lo, np.where(hi > lo, hi - lo, 1.0)
        self._q_pred = m.decoded[:, features.Q].astype(np.float64)  # (Nc, 5)
        self._sens_pred = (m.decoded[:, self._pos].astype(np.float64) - lo) / self._span  # (Nc, 8)

    # -- goal -----------------------------------------------------------------------------------
    def set_target(self, target: np.ndarray | None) -> None:
        """A new Cartesian goal (chest frame, m), or None: the goal disappears.

        Raises goals.Unreachable for a target no learned hand position lies near. The activity
        spreads over everything that can reach the goal (within plan.max_waves) at once (planning
        is fast next to motion), and the sensed state is read out among those active neurons."""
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
        """max |sensed q (5,) - neuron n's predicted q| (rad); the prediction is the decoder's."""
        return float(np.max(np.abs(q - self._q_pred[self.p.row([n])[0]])))

    def _sensed(self, a: np.ndarray) -> np.ndarray:
        if self.readout == "latent":
            return encode_states(self.p.model, a)
        return (a[self._pos] - self._lo) / self._span

    def _connected_tree(self) -> cKDTree:
        if self._tree_all is None:
            self._tree_all = self.p.tree_connected if self.readout == "latent" else cKDTree(self._sens_pred)
        return self._tree_all

    def relocalise(self, a: np.ndarray) -> tuple[int, float, int]:
        """(neuron, gap, nearest connected neuron) for the sensed state a (23,).

        The ``readout_k`` active neurons nearest the sensed state (``readout="sensed"``: by the
        positional sensations they predict; ``"latent"``: the encoded state in the map), those
        within ``readout_radius`` of the nearest, form its image; the most goal-activated of them
        (earliest wave: Alg. 2's lambda beta) is the answer. gap = (distance of the nearest active
        neuron) - (distance of the nearest connected one): how far the goal's activity is from
        covering the sensed state. Without a goal: the nearest connected neuron, gap 0."""
        x = self._sensed(a)
        d_all, k_all = self._connected_tree().query(x)
        nearest = int(self.p.model.connected[int(k_all)])
        if self._tree is None or self.loop._front is None:
            return nearest, 0.0, nearest
        d, k = self._tree.query(x, k=min(self.readout_k, self.active.size))
        d, k = np.atleast_1d(d), np.atleast_1d(k)
        if self.readout_radius is not None:
            k = k[d <= d[0] + self.readout_radius]
        cand = self.active[k]
        return int(cand[int(np.argmin(self.loop._wave[cand]))]), float(d[0] - d_all), nearest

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
        """Step until the loop stops (arrived, no goal, no path, stuck) or max_steps.

        ``on_step(k, self)`` runs before each step's sensing (change the goal or push the arm
        there). When the loop stops the arm is brought to rest at the last commanded position
        (``rest(q)`` when given, else two zero-velocity command rows). Event statuses: the
        ClosedLoop's ("moving", "arrived", "no_goal", "no_path", "stuck", ...) on the steps that
        ran the competition, "approach" / "reenter" on the steps that kept commanding a neuron
        the sensation has not confirmed yet.
        """
        trace = LoopTrace()
        last: np.ndarray | None = None  # efference copy: [q_cmd, qd_cmd] sent last
        moved = np.zeros(5)  # |the last command's step| per joint: how far the arm may lag behind it
        target: int | None = None  # the neuron being commanded (the competition's last winner)
        waited, budget, reentering = 0, self.max_approach, None
        for k in range(max_steps):
            if on_step:
                on_step(k, self)
            a = np.array(sense(), np.float64)
            q = a[features.Q]
            hand = arm.head_to_chest(a[features.VISION])
            tracking = last is not None and bool(np.all(np.abs(q - last[:5]) <= self.track_tol + moved))
            if not tracking:  # start, or pushed: command from where the arm is
                last = np.concatenate([q, np.clip(a[features.QD], -_STEP_VEL * VEL, _STEP_VEL * VEL)])
                moved = np.zeros(5)
            a[features.MOTOR] = last
            releasing = self.loop._release_left >= 0
            live = target is not None and self.loop._front is not None and self.loop._wave[target] >= 0
            err = self.prediction_error(q, target) if live else float("nan")
            gap = float("nan")
            if live and err <= self.confirm_tol:  # the sensation confirms the prediction
                r, how = target, "confirmed"
            elif live and tracking and waited < budget and not releasing:  # on its way there
                waited += 1
                trace.events.append(LoopEvent(k, target, target, "reenter" if reentering == target else "approach",
                                              hand, err, False))
                nxt = self._command(target, last)
                act(np.vstack([last, nxt]))
                last, moved = nxt, np.abs(nxt[:5] - last[:5])
                continue
            else:
                r, gap, nearest = self.relocalise(a)
                how = "relocalised"
                if gap > self.cover and not releasing and self.uncovered != "take" and reentering != r:
                    if self.uncovered == "stop":
                        r = nearest  # inactive: the competition finds no path from here
                    else:  # re-enter the goal's bundles: command r until the sensation confirms it
                        target, waited, budget, reentering = r, 1, self.max_reentry, r
                        trace.events.append(LoopEvent(k, r, r, "reenter", hand, err, True, gap))
                        nxt = self._command(r, last)
                        act(np.vstack([last, nxt]))
                        last, moved = nxt, np.abs(nxt[:5] - last[:5])
                        continue
            n = self.loop.step(r)
            target, waited, budget, reentering = n, 0, self.max_approach, None
            trace.events.append(LoopEvent(k, r, n, self.loop.status, hand, err, how == "relocalised", gap))
            if n is None:
                if self.loop.status == "waiting":
                    continue
                trace.stopped_at = k
                break
            nxt = self._command(n, last)
            act(np.vstack([last, nxt]))
            last, moved = nxt, np.abs(nxt[:5] - last[:5])
        if last is not None:  # come to rest where the plan ended
            stop = np.concatenate([last[:5], np.zeros(5)])
            if np.any(last[5:] != 0):
                act(np.vstack([last, stop, stop]))
            if rest is not None:
                rest(last[:5])
        return trace
