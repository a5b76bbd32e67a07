"""Closed-loop reaching (paper III-B, properties 3 and 4): the planner steps with the body.

At every step the SENSED state decides the current neuron r of Alg. 2; the competition
(shared/planning/loop.py ClosedLoop) picks the next neuron; its decoded motor state is commanded for
one step. A perturbation (the arm pushed elsewhere) shows up as another current neuron; a changed
goal restarts spreading; a removed goal lets activity decay below threshold and the arm stops. No
forward or inverse kinematics anywhere: the robot knows only its learned map (encoder, neurons,
synapses, and what each neuron's decoded state predicts it will sense).

The body is reached through callables so that the same loop drives a Sim in this process
(``SimBody``) or a sim over Zenoh: ``sense() -> a (23,)``, ``act(cmd (T, 10)) -> None`` (continue
from the current state, keep moving) and optionally ``rest(q (5,)) -> None`` (hold q until the arm
is still).

Every mechanism in ``ClosedLoopReacher`` comes with the measurement that justifies it, in
docs/measurements/planning.md (benchmarks/bench_closed_loop.py reproduces them;
tests/unit/test_properties_learned.py asserts the properties on a small learned map). The
tunables are ``ClosedLoopConf`` (config section ``loop``).
"""

from __future__ import annotations

import dataclasses
import threading
import weakref
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from reach.shared.body import arm, features
from reach.shared.config import ClosedLoopConf, PlanConf
from reach.shared.errors import BadRequest
from reach.shared.planning.loop import ClosedLoop
from reach.shared.planning.reach_planner import ReachPlanner

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]
_LIM = arm.LIMITS[:arm.N_ACTIVE]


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
    this loop). ``act`` runs ``Sim.execute(cmd, settle=False)``.
    """

    def __init__(self, sim) -> None:
        self.sim = sim

    def sense(self) -> np.ndarray:
        s = self.sim.state()
        return features.assemble(s.q[None], s.qd[None], s.q[None], s.qd[None], s.hand_head[None])[0]

    def act(self, cmd: np.ndarray) -> None:
        self.sim.execute(cmd, settle=False)

    def rest(self, q: np.ndarray) -> None:
        stop = np.concatenate([np.asarray(q, np.float64), np.zeros(5)])
        self.sim.execute(np.vstack([stop, stop]))


# The positional sensations a neuron predicts: its decoded joint positions and hand (head frame).
_POS = np.r_[np.arange(features.DIM)[features.Q], np.arange(features.DIM)[features.VISION]]


class _ReadoutSpace:
    """What every closed loop on one model reads the sensed state against: the connected neurons'
    predicted positions in the model's own min-max units (the autoencoder's input scale), and
    their tree. Made once per ReachPlanner (they took 50 + 170 ms per reach on the eight-start
    model, all of it in the first command's control step)."""

    def __init__(self, planner: ReachPlanner) -> None:
        m = planner.model
        lo, hi = m.norm_lo[_POS].astype(np.float64), m.norm_hi[_POS].astype(np.float64)
        self.lo, self.span = lo, np.where(hi > lo, hi - lo, 1.0)
        self.q_pred = m.decoded[:, features.Q].astype(np.float64)  # (Nc, 5) rad
        self.sens_pred = (m.decoded[:, _POS].astype(np.float64) - lo) / self.span  # (Nc, 8)
        self._tree: cKDTree | None = None
        self._lock = threading.Lock()

    def tree(self) -> cKDTree:
        with self._lock:
            if self._tree is None:
                self._tree = cKDTree(self.sens_pred)
            return self._tree


_SPACES: "weakref.WeakKeyDictionary[ReachPlanner, _ReadoutSpace]" = weakref.WeakKeyDictionary()
_SPACES_LOCK = threading.Lock()


def prepare(planner: ReachPlanner) -> None:
    """Make the read-out space of ``planner``'s model now (a service does it when it loads a
    model, so the first reach's first command does not wait ~0.2 s for it)."""
    _space(planner).tree()


def _space(planner: ReachPlanner) -> _ReadoutSpace:
    with _SPACES_LOCK:
        sp = _SPACES.get(planner)
        if sp is None:
            sp = _SPACES[planner] = _ReadoutSpace(planner)
        return sp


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
       refractory set is cleared (shared/planning/loop.py ClosedLoop). RE-ENTER: when even the nearest
       active neuron is ``cover`` farther than the nearest connected one (the goal's activity does
       not cover where the arm is), that neuron is commanded (approached, up to ``max_reentry``
       steps) until the sensation confirms it, and only then does the competition run from it.
    3. ClosedLoop.step(current) -> the next neuron, or a stop (arrived, goal gone, no path, stuck).
    4. Command the next neuron's decoded motor state one dt later, rate-limited to ``step_vel``
       (1.8) x the velocity limits (the sim refuses 2 x). When the loop stops, hold the last position.

    Why each mechanism (the figures, with the protocol that gave them, are in
    docs/measurements/planning.md, section closed loop): CONFIRM / APPROACH keep the loop from
    relocalising every step (which wanders); reading the sensed state by predicted positions
    instead of the encoder avoids reading a moving arm into other bundles; an image of
    ``readout_k`` neurons competing by goal activity keeps paths short; RE-ENTER keeps a goal far
    from the arm from being taken as reached; a continuous body (no settle hold) keeps the sensed
    velocities like the babbled ones. confirm_tol and track_tol sit between the babbled arm's
    tracking error and the smallest push.

    Known floor: arrival is declared on the map (a goal neuron with no successor of higher beta);
    the remaining error is the decoder's (a goal neuron's decoded hand vs where its decoded
    joints put the hand), as for the open-loop plan.
    """

    def __init__(self, planner: ReachPlanner, conf: PlanConf, dt: float, loop: ClosedLoopConf | None = None,
                 **overrides) -> None:
        """planner: the model's ReachPlanner; conf: plan (default mode's lam, max_waves, goal image);
        dt: s per step; loop: the closed loop's tunables (None: the defaults); overrides: keyword
        replacements of ClosedLoopConf fields (the ablations of benchmarks/bench_closed_loop.py)."""
        lc = dataclasses.replace(loop or ClosedLoopConf(), **overrides)
        if lc.readout not in ("latent", "sensed"):
            raise ValueError("readout: latent | sensed")
        if lc.uncovered not in ("reenter", "stop", "take"):
            raise ValueError("uncovered: reenter | stop | take")
        if planner.vision != "hand":  # its body senses and relocalises in the paper's 23
            raise BadRequest("the closed loop reads the paper's layout (ae.vision = hand); a model learned with "
                             "vision arm plans open-loop only", field="ae.vision")
        self.p, self.conf, self.dt, self.loop_conf = planner, conf, dt, lc
        self.confirm_tol, self.track_tol, self.max_approach = lc.confirm_tol, lc.track_tol, lc.max_approach
        self.readout, self.readout_k, self.readout_radius = lc.readout, max(1, int(lc.readout_k)), lc.readout_radius
        self.cover, self.uncovered, self.max_reentry = lc.cover, lc.uncovered, lc.max_reentry
        self.step_vel = lc.step_vel
        self.loop = ClosedLoop(planner.graph, conf, release_steps=lc.release_steps)
        self.active = np.zeros(0, np.int64)
        self._tree: cKDTree | None = None  # over the active neurons, in readout coordinates (built on need)
        self._active_row = np.zeros(0, bool)  # over connected rows: active for the current goal
        self._tree_all: cKDTree | None = None  # over all connected neurons (built on first use)
        sp = _space(planner)
        self._pos, self._lo, self._span = _POS, sp.lo, sp.span
        self._q_pred, self._sens_pred = sp.q_pred, sp.sens_pred
        self._space = sp

    @property
    def last_neuron(self) -> int | None:
        """The current neuron of the last step of the running (or last) ``run``: what the sensed
        state was read as (None before the first step)."""
        tr = getattr(self, "trace", None)
        return tr.events[-1].current if tr is not None and tr.events else None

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
        self.active = self.loop.active_neurons(self.conf.max_waves)
        # The active neurons' own tree is built only when a read-out needs it (see relocalise):
        # building it took 66-142 ms on the eight-start model, a goal change's whole control step.
        self._tree = None
        self._active_row = np.zeros(len(self.p.model.connected), bool)
        self._active_row[self.p.row(self.active)] = True

    def _active_tree(self) -> cKDTree:
        if self._tree is None:
            x = self.p.model.W[self.active] if self.readout == "latent" else self._sens_pred[self.p.row(self.active)]
            self._tree = cKDTree(np.asarray(x, np.float64))
        return self._tree

    def _near(self, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(distances, rows into model.connected) of the 64k connected neurons nearest x."""
        d, i = self._connected_tree().query(x, k=min(64 * k, len(self._active_row)))
        return np.atleast_1d(d), np.atleast_1d(i)

    def _nearest_active(self, x: np.ndarray, k: int,
                        near: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(distances, neurons) of the k active neurons nearest x, nearest first, found among the
        64k nearest connected neurons (the tree every goal shares): exact, and no tree to build
        per goal; when fewer than k of those are active, the active neurons' own tree. On the
        eight-start model (a goal activates ~9 % of the map) the start states of 40 reaches found
        k = 16 among the 4k nearest in 42 %, 16k 95 %, 64k 100 % (0.42 ms a query; building the
        active neurons' tree took ~15-20 ms). ``near``: ``_near(x, k)`` when the caller has it."""
        d, i = near if near is not None else self._near(x, k)
        on = self._active_row[i]
        if int(on.sum()) >= k:
            return d[on][:k], self.p.model.connected[i[on][:k]]
        d, j = self._active_tree().query(x, k=k)
        return np.atleast_1d(d), self.active[np.atleast_1d(j)]

    # -- reading the sensed state -----------------------------------------------------------------
    def prediction_error(self, q: np.ndarray, n: int) -> float:
        """max |sensed q (5,) - neuron n's predicted q| (rad); the prediction is the decoder's."""
        return float(np.max(np.abs(q - self._q_pred[self.p.row([n])[0]])))

    def _sensed(self, a: np.ndarray) -> np.ndarray:
        if self.readout == "latent":
            return self.p.encoder.encode(a)
        return (a[self._pos] - self._lo) / self._span

    def _connected_tree(self) -> cKDTree:
        if self._tree_all is None:
            self._tree_all = self.p.tree_connected if self.readout == "latent" else self._space.tree()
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
        if not self.active.size or not self.loop.has_goal:
            _, k_all = self._connected_tree().query(x)
            nearest = int(self.p.model.connected[int(k_all)])
            return nearest, 0.0, nearest
        k = min(self.readout_k, self.active.size)
        near = self._near(x, k)  # one query: its first is the nearest connected neuron
        d_all, nearest = float(near[0][0]), int(self.p.model.connected[int(near[1][0])])
        d, cand = self._nearest_active(x, k, near)
        if self.readout_radius is not None:
            cand = cand[d <= d[0] + self.readout_radius]
        return int(cand[int(np.argmin(self.loop.wave_of(cand)))]), float(d[0] - d_all), nearest

    # -- the loop ---------------------------------------------------------------------------------
    def _command(self, n: int, last: np.ndarray) -> np.ndarray:
        """The next command row [q, qd]: neuron n's decoded motor state, rate-limited from last."""
        nxt = self.p.model.decoded[self.p.row([n])[0], features.MOTOR].astype(np.float64)
        dq = np.clip(nxt[:5] - last[:5], -self.step_vel * VEL * self.dt, self.step_vel * VEL * self.dt)
        nxt[:5] = np.clip(last[:5] + dq, _LIM[:, 0], _LIM[:, 1])
        nxt[5:] = np.clip(nxt[5:], -self.step_vel * VEL, self.step_vel * VEL)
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
        trace = self.trace = LoopTrace()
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
                last = np.concatenate([q, np.clip(a[features.QD], -self.step_vel * VEL, self.step_vel * VEL)])
                moved = np.zeros(5)
            a[features.MOTOR] = last
            releasing = self.loop.releasing
            live = target is not None and self.loop.has_goal and self.loop.wave_of(target) >= 0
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
