"""Reaching with a learned model: start and goal into the map, Alg. 2, the path back out to A.

``ReachPlanner(model)`` prepares the model once (the planning graph, its scratch pool, the
encoder, k-d trees over the connected neurons and their decoded hand positions); ``plan(...)``
then answers a reach in the mode ``conf.mode`` names (shared/planning/modes):

1. start: joint angles (a resting state a = [q, 0, q, 0, hand(q)]) or a motor-sensory state,
   made into the mode's StartImage (the nearest connected neuron, or a start group);
2. goal: a Cartesian target (image of completion over the visual subspace,
   shared/planning/goals.py) or a goal state (the paper's single goal neuron), made into the
   mode's GoalImage;
3. the mode's plan on the map, and its replan hook (default mode: a wider goal on no path);
4. the neuron path decoded to A (``transform(W[r])``): motor commands and predicted sensations,
   played by the time law of shared/planning/time_law.py (smoothed first when the mode smooths).

With a scene (``plan(..., scene=...)``) the neurons whose decoded hand lies inside an obstacle
(plus the margin) are inhibited (shared/planning/inhibition.py): the start and goal images leave
them out and the mode's spreading never passes them; a target inside an obstacle is refused
(BadRequest naming ``obstacles``). Only modes with ``inhibits`` plan around obstacles.

Plans may run concurrently from several threads on one ReachPlanner: each takes its own
Scratch from the planner's pool.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from reach.shared.body import arm, features, kinematics
from reach.shared.body.scene import Scene, Sphere
from reach.shared.config import PlanConf
from reach.shared.errors import BadRequest
from reach.shared.learning.body_error import decoded_elbow_wrist
from reach.shared.learning.encoder import Encoder
from reach.shared.learning.model import Model
from reach.shared.planning import body_template, entry, goals, inhibition
from reach.shared.planning.clear_smoothing import clear_smoothed
from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.hand_grid import HandGrid
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.modes import MODES, mode_of
from reach.shared.planning.result import PlanResult, Reason
from reach.shared.planning.scratch import ScratchPool
from reach.shared.planning.time_law import along_path, smooth_path, time_law
from reach.shared.planning.wavefront import seed_order

PALM = (body_template.PALM_GRID, body_template.PALM_LAYERS)  # the template's palm spheres: (grid, layers)


@dataclass(frozen=True, kw_only=True, eq=False)
class ReachPlan:
    """One reach planned on a learned model."""

    reached: bool
    reason: Reason
    steps: int
    neurons: np.ndarray  # (L,) fired neurons, start first
    path_states: np.ndarray  # (L, 23) decoded states of the path (the plan as the paper has it)
    path_latent: np.ndarray  # (L, d) the path in A' (unit-ball coordinates)
    planned_q: np.ndarray  # (L or L+1, 5) the joint path the mode commands, one point per neuron
    #                        (start prefix included; after smoothing when the mode smooths)
    commands: np.ndarray  # (T, 10) [q_cmd, qd_cmd] every dt, ready for the sim
    predicted_hand: np.ndarray  # (T, 3) chest frame, the sensation the plan predicts
    start_neuron: int
    goal_neurons: np.ndarray
    mode: str
    timing_ms: dict[str, float] = field(default_factory=dict)
    result: PlanResult | None = None
    inhibited: np.ndarray | None = None  # (N,) bool the neurons the scene inhibited (None: no scene)
    entry_rad: float | None = None  # entered the map by a direct move this large (rad, largest joint); None: no
    clearance: float | None = None  # with a scene: the clearance (m) of the plan returned (plan.clearance_ladder)
    error_kappa: float | None = None  # with a scene: the body error's multiple it was grown by (plan.error_ladder)
    smooth_sigma: float = 0.0  # the width (neurons) planned_q was smoothed with, 0: not (plan.smooth_check narrows it)


def ladders(conf: PlanConf) -> tuple[list[float], list[float]]:
    """The clearances (m) and body-error multiples a plan around obstacles tries, in order:
    plan.clearance_ladder largest first, then plan.hand_clearance; plan.error_ladder largest first,
    then 0 (ReachPlanner.plan)."""
    ladder = sorted({float(c) for c in conf.clearance_ladder} - {float(conf.hand_clearance)}, reverse=True)
    return [*ladder, float(conf.hand_clearance)], [*sorted({float(k) for k in conf.error_ladder} - {0.0},
                                                           reverse=True), 0.0]


def rest_state(q: np.ndarray, vision: str = "hand") -> np.ndarray:
    """The motor-sensory state (23,) (29: vision arm) of the arm resting at joints q (5,):
    commanded = measured; what the camera sees is a stand-in for the sim's view of that pose."""
    q = np.asarray(q, np.float64)
    hand = arm.chest_to_head(kinematics.fk_hand(q))
    z = np.zeros(5)
    ew = None
    if vision == "arm":  # rows elbow, wrist of kinematics.POINT_NAMES
        ew = arm.chest_to_head(kinematics.joint_positions(q)[[2, 3]]).reshape(1, 6)
    return features.assemble(q[None], z[None], q[None], z[None], hand[None], ew)[0]


class ReachPlanner:
    """A model prepared for planning (graph, scratch pool, encoder and trees built once)."""

    def __init__(self, model: Model, dt: float = 0.05, min_duration: float = 1.0):
        self.model = model
        self.graph = PlanGraph(model.B)
        self.scratch = ScratchPool(self.graph.n)
        self.encoder = Encoder(model)
        self.tree_connected, tree_hand = goals.build_trees(model)
        self.tree_hand = HandGrid.of(model.hand, tree_hand)  # the k-d tree's answers, the ball query compiled
        self.dt, self.min_duration = dt, min_duration
        # neurons that can start a movement: connected ones with at least one successor
        out_deg = np.diff(self.graph.B.indptr)
        self.movers = np.flatnonzero(out_deg > 0).astype(np.int64)
        # the start image lives on the measured joint positions (normalised like the model does)
        lo, hi = model.norm_lo[features.Q], model.norm_hi[features.Q]
        self._q_scale = (lo, np.where(hi > lo, hi - lo, 1.0))
        self.q_span = self._q_scale[1]  # (5,) rad, each joint's range in the model (entry distances)
        q_movers = model.decoded[self.row(self.movers)][:, features.Q].astype(np.float64)
        self.tree_movers = cKDTree((q_movers - lo) / self._q_scale[1])
        self._tree_postures: cKDTree | None = None  # every connected neuron's decoded joints (posture_neurons)
        self._tree_lock = threading.Lock()  # concurrent plans build it once
        # masks of the scenes seen (a few), by (scene, clearance, body, body error's multiple, body source)
        self._inhibited: dict[tuple[Scene, float, str, float, str, tuple[int, int]], np.ndarray] = {}
        # their bodies' distances, with the cap and the error multiple they were measured to
        self._distances: dict[tuple[Scene, str, str, tuple[int, int]], tuple[float, float, np.ndarray]] = {}
        # the layout of a(t) the model learned (features.VISIONS): with "arm" it decodes elbow and wrist
        self.vision = features.vision_of(model.decoded.shape[1])
        self._ew: np.ndarray | None = None
        self._err: np.ndarray | None = None  # Model.body_error in float64 (_body_error), made on first use
        self._fm: tuple[np.ndarray, np.ndarray | None] | None = None  # bodies("forward"), made on first use
        self._warm_up()

    def _warm_up(self) -> None:
        """One trivial plan (a mover to itself), one time law, one ball query and one scene's
        distances, so that the compiled kernels are loaded (or, on a fresh checkout, compiled:
        seconds) for this graph's array types now and not in the first request."""
        if self.movers.size:
            m0 = int(self.movers[0])
            with self.scratch.take() as s:
                for mode in ("default", "weighted"):
                    MODES[mode].plan(self.graph, StartImage.of(m0), GoalImage.seeded([m0]), PlanConf(), s)
        q = np.zeros((4, arm.N_ACTIVE))
        q[-1] += 0.1
        u, _ = time_law(smooth_path(q, PlanConf().smooth_sigma), self.dt, self.min_duration)
        along_path(u, q[:, :3])
        # the goal image's ball query and a scene's distances for this map's bodies (on one neuron:
        # loading a cached kernel took 100-170 ms at a service's first request with obstacles)
        m = self.model
        if len(m.hand):
            self.tree_hand.ball(np.asarray(m.hand[0], np.float64), 0.01)
            seed_order(np.zeros(64, np.int64))  # a wide goal image's counting sort (64 seeds and more)
            probe = Scene(obstacles=(Sphere(centre=tuple(map(float, m.hand[0])), radius=0.01),))
            if self.vision == "arm":  # its bodies: the chain and the template (the whole ew is built on first use)
                ew = self._elbow_wrist_of(m.decoded[:1])
                inhibition.distances(m.hand[:1], ew, probe, 0.05)
                body_template.template_distances(m.hand[:1], ew, probe, 0.05)
            else:
                inhibition.distances(m.hand[:1], None, probe, 0.05)

    def inhibited(self, scene: Scene, clearance: float = 0.0, body: str = "points",
                  upto: float | None = None, kappa: float = 0.0, source: str = "decoded",
                  palm: tuple[int, int] = PALM) -> np.ndarray:
        """(N,) bool: the neurons ``scene`` inhibits (their predicted body within the margin and
        ``clearance`` m of an obstacle; body: plan.body, "points" the decoded points, "template"
        the arm's shape on them, shared/planning/body_template.py; source: plan.body_source, whose
        prediction of the body, ``bodies``; palm: plan.palm_grid and plan.palm_layers, the template's palm
        spheres); once per scene, clearance, body, kappa, source and palm. kappa > 0: each neuron's clearance grows by kappa times its body error
        (Model.body_error, shared/learning/body_error.py; plan.error_ladder), BadRequest naming
        plan.error_ladder for a model without one.
        upto: the largest clearance (m) the plan will ask of this scene (the ladder's first rung):
        the body's distances to the scene are measured up to it once, and each rung's mask is a
        comparison of them (``scene_distances``)."""
        if float(clearance) < 0.0:  # the distances stop below the margin: a smaller grow would miss neurons
            raise ValueError(f"clearance: must be >= 0 m, got {clearance}")
        palm = (int(palm[0]), int(palm[1])) if body == "template" else PALM  # the points body has no palm
        key = (scene, float(clearance), body, float(kappa), source, palm)
        mask = self._inhibited.get(key)
        if mask is None:
            if len(self._inhibited) >= 32:  # a client placing obstacles anew every call (E8: 6-8 masks a scene)
                self._inhibited.clear()
            grow = float(scene.margin + float(clearance))
            reach = grow if upto is None else max(grow, float(scene.margin + float(upto)))
            d = self.scene_distances(scene, body, reach, kappa, source, palm)
            if kappa > 0:  # each neuron's own grow, measured as far (scene_distances' caps)
                grow = grow + float(kappa) * self._body_error()
            mask = inhibition.mask_of(d, self.model.connected, self.graph.n, grow)
            mask.flags.writeable = False  # shared by every plan of the scene (and their gathered copy)
            self._inhibited[key] = mask
        return mask

    def _body_error(self) -> np.ndarray:
        """(Nc,) float64 m, the model's body error (converted once); BadRequest when it has none."""
        if self._err is None:
            if self.model.body_error is None:
                raise BadRequest(f"plan.error_ladder: model {self.model.version} keeps no body error (learned "
                                 "before it was kept): learn it again, or plan with plan.error_ladder = []",
                                 field="plan.error_ladder")
            self._err = np.asarray(self.model.body_error, np.float64)
        return self._err

    def scene_distances(self, scene: Scene, body: str, cap: float, kappa: float = 0.0,
                        source: str = "decoded", palm: tuple[int, int] = PALM) -> np.ndarray:
        """(Nc,) float64 m, per row of model.connected: the smallest distance of the neuron's
        predicted body (``inhibited``'s body) to an obstacle of ``scene`` when below its cap, ``cap``
        + ``kappa`` times its body error (m; kappa > 0 needs Model.body_error), or, kept from an
        earlier call, a larger one; else inf; below the scene's margin, any value below it (a
        neuron there is inhibited at every clearance >= 0). So ``d < margin + clearance + k * err``
        is the mask of any clearance in [0, cap - margin] and k in [0, kappa]. Each neuron measured
        only as far as its own cap: a cap grown by the largest body error for every neuron measured
        E8's arm map 1.33-1.41x as long (docs/benchmarks.md, section scene_masks_own_caps). Kept per scene, body
        source (``bodies``) and palm (the template's (grid, layers)); a cap or kappa the kept one does not
        cover measures again."""
        palm = (int(palm[0]), int(palm[1])) if body == "template" else PALM
        key, cap, kappa = (scene, body, source, palm), float(cap), float(kappa)
        got = self._distances.get(key)
        if got is not None and got[0] >= cap and got[1] >= kappa:
            return got[2]
        if len(self._distances) >= 8:  # 8 bytes per connected neuron each
            self._distances.clear()
        floor = min(float(scene.margin), cap)
        caps = cap + kappa * self._body_error() if kappa > 0 else cap
        self._check_body(body, source)
        hand, ew = self.bodies(source)
        if body == "template":
            d = body_template.template_distances(hand, ew, scene, caps, floor, grid=palm[0], layers=palm[1])
        else:
            d = inhibition.distances(hand, ew, scene, caps, floor)
        d.flags.writeable = False
        kept = self._distances.get(key)
        if kept is None or not (kept[0] >= cap and kept[1] >= kappa):  # a concurrent plan's wider one stays
            self._distances[key] = (cap, kappa, d)
        return d

    def _check_body(self, body: str, source: str = "decoded") -> None:
        """BadRequest (field plan.body) for the template on a map that does not know the forearm,
        (field plan.body_source) for the forward model's body on a model learned without one."""
        if body == "template" and self.vision != "arm":
            raise BadRequest("plan.body: the template needs a map that knows elbow and wrist "
                             f"(a model learned with ae.vision = arm); this one learned {self.vision!r}",
                             field="plan.body")
        if source == "forward" and self.model.forward_body is None:
            raise BadRequest(f"plan.body_source: model {self.model.version} keeps no forward model's body "
                             "(learn with ae.body_model = forward, or plan with plan.body_source = decoded)",
                             field="plan.body_source")
        if source not in ("decoded", "forward"):
            raise BadRequest(f"plan.body_source: {source!r} is not one of decoded, forward", field="plan.body_source")

    def bodies(self, source: str = "decoded") -> tuple[np.ndarray, np.ndarray | None]:
        """(hand (Nc, 3), elbow and wrist (Nc, 6) or None for the paper's layout), float32 m, chest
        frame, per connected neuron: the body obstacles are checked on. source "decoded": the
        decoder's (Model.hand, elbow_wrist); "forward": the learned forward model's at the neuron's
        decoded joints (Model.forward_body, shared/learning/forward_model.py). Built once."""
        if source == "decoded":
            return self.model.hand, self.elbow_wrist()
        if self._fm is None:
            self._check_body("points", source)
            with self._tree_lock:  # concurrent plans build it once
                if self._fm is None:
                    fb = np.asarray(self.model.forward_body, np.float32)  # (Nc, P, 3): elbow, wrist, hand or hand
                    self._fm = (np.ascontiguousarray(fb[:, -1]),
                                np.ascontiguousarray(fb[:, :2].reshape(len(fb), 6)) if fb.shape[1] == 3 else None)
        return self._fm

    def check_state(self, a: np.ndarray) -> None:
        """BadRequest (field state) unless a has the model's width (23, or 29 with vision arm)."""
        shape, dim = np.shape(a), features.dim_of(self.vision)
        if shape != (dim,):
            raise BadRequest(f"state: this model learned {dim} features (ae.vision = {self.vision}), "
                             f"got shape {list(shape)}", field="state")

    def elbow_wrist(self) -> np.ndarray | None:
        """The elbow and wrist each connected neuron predicts, (Nc, 6) float32 m, chest frame
        (decoded from the head frame, as model.hand is); None for the paper's layout. Built once."""
        if self._ew is None and self.vision == "arm":
            self._ew = self._elbow_wrist_of(self.model.decoded)
        return self._ew

    @staticmethod
    def _elbow_wrist_of(decoded: np.ndarray) -> np.ndarray:
        """(k, 6) float32 m, chest frame: the elbow and wrist of decoded states (k, D) of the arm layout."""
        return decoded_elbow_wrist(decoded).reshape(len(decoded), 6).astype(np.float32)

    # -- start and goal -----------------------------------------------------------------------
    def neuron_of_state(self, a: np.ndarray) -> int:
        """The connected neuron nearest the motor-sensory state a (23,) (29: a model with vision arm)."""
        self.check_state(a)
        return goals.state_goal(self.model, self.encoder.encode(np.asarray(a, np.float64)), self.tree_connected)

    def start_neuron(self, joints: np.ndarray | None = None, state: np.ndarray | None = None) -> int:
        """The paper's start: the connected neuron nearest the start state."""
        if (joints is None) == (state is None):
            raise ValueError("start: give joints or state")
        return self.neuron_of_state(rest_state(joints, self.vision) if joints is not None else state)

    def start_group(self, joints: np.ndarray | None = None, state: np.ndarray | None = None,
                    k: int = 16) -> np.ndarray:
        """A start image over the proprioceptive positions: the k neurons whose decoded joint
        positions are nearest the start's, among those with a successor (a neuron without one
        cannot begin a movement), nearest first (k,) int64.

        Why not the nearest neuron in A': from a start that no babbled trajectory began at, the
        nearest state at rest is a babbled trajectory's end, whose only way out is none; the
        bundles pass through that pose only in motion (docs/measurements/planning.md)."""
        if (joints is None) == (state is None):
            raise ValueError("start: give joints or state")
        q = np.asarray(joints if joints is not None else np.asarray(state)[features.Q], np.float64)
        lo, span = self._q_scale
        _, rows = self.tree_movers.query((q - lo) / span, k=min(k, len(self.movers)))
        return self.movers[np.atleast_1d(rows)]

    def posture_neurons(self, q: np.ndarray) -> np.ndarray:
        """The connected neuron whose decoded joint positions are nearest each posture q (k, 5)
        rad (scaled as the start image's), (k,) int64: the map's prediction of the body at a
        posture it may never have been in (the entry move's check, shared/planning/entry.py).
        Its k-d tree is built on first use (0.1-0.2 s on the eight-start model)."""
        lo, span = self._q_scale
        if self._tree_postures is None:
            with self._tree_lock:
                if self._tree_postures is None:
                    self._tree_postures = cKDTree((self.model.decoded[:, features.Q].astype(np.float64) - lo) / span)
        _, rows = self._tree_postures.query((np.atleast_2d(np.asarray(q, np.float64)) - lo) / span)
        return self.model.connected[np.asarray(rows, np.int64)]

    def goal_of_target(self, target: np.ndarray, conf: PlanConf,
                       inhibited: np.ndarray | None = None) -> GoalImage:
        """The image of completion of a Cartesian target (3,) m in the mode conf.mode; raises
        goals.Unreachable when no learned hand position lies within conf.reach_tolerance of it.
        Its radius is conf.goal_radius, widened to 1.5 x the nearest hand's distance.
        inhibited: (N,) bool, neurons left out of the image (obstacles), carried by it."""
        target = np.asarray(target, np.float64)
        d_min, _ = self.tree_hand.query(target)
        if d_min > conf.reach_tolerance:
            raise goals.Unreachable(target, conf.reach_tolerance, float(d_min))
        radius = max(conf.goal_radius, 1.5 * float(d_min))
        goal = mode_of(conf.mode).goal_image(self, target, radius, conf)
        return goal if inhibited is None else inhibition.goal_image(goal, inhibited)

    def row(self, neurons: np.ndarray) -> np.ndarray:
        """Rows of model.connected / decoded / hand for connected neuron indices."""
        return np.searchsorted(self.model.connected, np.asarray(neurons, np.int64))

    # -- planning -----------------------------------------------------------------------------
    def plan(self, conf: PlanConf, target: np.ndarray | None = None, goal_state: np.ndarray | None = None,
             start_joints: np.ndarray | None = None, start_state: np.ndarray | None = None,
             record: bool = False, scene: Scene | None = None) -> ReachPlan:
        """One reach from start_joints (5,) rad or start_state (23,) to a target (3,) m (chest
        frame) or goal_state (23,), in the mode conf.mode (BadRequest for an unknown one),
        around the obstacles of ``scene`` (None or empty: none).

        With a scene and ``conf.clearance_ladder``: the ladder's clearances (largest first), then
        conf.hand_clearance, first without the entry move, then (plan.entry = nearest) again with
        it; the first plan that reaches is returned (a clearance whose images are all inhibited
        counts as not reaching), else the last one's. So a path along the bundles at any
        clearance comes before a direct move into the map, and the entry's move at the largest
        clearance before one at a smaller; the direct move itself, which no bundle vouches for, is
        checked at the ladder's largest clearance whatever the rung (measured on validation goals:
        docs/measurements/entry.md). With ``conf.error_ladder`` that whole sequence runs first with
        every neuron's clearance grown by each multiple of its body error (largest first), then
        without (Model.body_error: where the map's prediction was off in babbling, it keeps
        further away; docs/measurements/hand_clearance.md). timing_ms["total"] counts every try;
        ReachPlan.clearance and .error_kappa say which try it is."""
        self._check_body(conf.body, conf.body_source)  # with or without a scene: the same request gets the same answer
        kw = dict(target=target, goal_state=goal_state, start_joints=start_joints, start_state=start_state,
                  record=record, scene=scene)
        rungs, kappas = ladders(conf)
        if not scene or (len(rungs) == 1 and len(kappas) == 1):
            return self._plan_once(conf, **kw)
        t0 = time.perf_counter()
        if target is not None:  # refused whatever the clearance (it grows the map's obstacles, not the scene)
            inhibition.refuse_target(scene, target)
        if len(kappas) > 1:
            self._body_error()  # a model without one: the error before any try
        tries = [(c, "none") for c in rungs] + ([(c, conf.entry) for c in rungs] if conf.entry != "none" else [])
        tries = [(k, c, way) for k in kappas for c, way in tries]

        memo: dict = {}  # the tries' images before the mask (the same for every clearance and entry)

        def once(k: float, c: float, way: str, last: bool = False) -> ReachPlan:
            return self._plan_once(dataclasses.replace(conf, hand_clearance=c, entry=way), entry_clearance=rungs[0],
                                   memo=memo, kappa=k, final=last, **kw)

        for k, c, way in tries[:-1]:
            try:
                rp = once(k, c, way)
            except BadRequest as e:
                if e.field != "obstacles":
                    raise
                continue  # every start or goal neuron inhibited at this clearance: the next one
            if rp.reached:
                break
        else:  # none reached: the last try's plan (or its BadRequest)
            rp = once(*tries[-1], last=True)
        rp.timing_ms["total"] = 1e3 * (time.perf_counter() - t0)
        return rp

    def _plan_once(self, conf: PlanConf, target: np.ndarray | None = None, goal_state: np.ndarray | None = None,
                   start_joints: np.ndarray | None = None, start_state: np.ndarray | None = None,
                   record: bool = False, scene: Scene | None = None,
                   entry_clearance: float | None = None, memo: dict | None = None, kappa: float = 0.0,
                   final: bool = True) -> ReachPlan:
        """plan() at one clearance (conf.hand_clearance), each neuron's grown by kappa times its body
        error; a direct move into the map is checked at ``entry_clearance`` (m; None or smaller:
        conf.hand_clearance). memo: the start and goal images before the mask, kept across the
        tries of one plan (filled here when empty). final: this plan is returned whatever it reaches;
        False: a ladder's try, returned only if it reaches, so plan.smooth_check's path check is
        left out when it does not (its smoothing is then the plain one; the plan is thrown away)."""
        t0 = time.perf_counter()
        mode = mode_of(conf.mode)
        for a in (start_state, goal_state):
            if a is not None:
                self.check_state(a)
        mask = None
        if scene:
            if not getattr(mode, "inhibits", False):
                raise BadRequest(f"obstacles: mode {conf.mode!r} does not plan around obstacles "
                                 f"({' | '.join(m for m, x in MODES.items() if getattr(x, 'inhibits', False))} does)",
                                 field="obstacles")
            if target is not None:
                inhibition.refuse_target(scene, target)
            palm = (conf.palm_grid, conf.palm_layers)
            mask = self.inhibited(scene, conf.hand_clearance, conf.body, upto=entry_clearance, kappa=kappa,
                                  source=conf.body_source, palm=palm)
        # the images before the mask depend on neither the clearance nor the entry: a ladder's tries share them
        memo = {} if memo is None else memo
        if "start" not in memo:
            memo["start"] = mode.start_image(self, conf, start_joints, start_state)
        start = memo["start"] if mask is None else inhibition.start_image(memo["start"], mask)
        if "goal" not in memo:
            if target is not None:
                memo["goal"] = self.goal_of_target(np.asarray(target, np.float64), conf)
            elif goal_state is not None:
                memo["goal"] = mode.goal_at(self.neuron_of_state(goal_state))
            else:
                raise ValueError("goal: give a target or a state")
        goal = memo["goal"] if mask is None else inhibition.goal_image(memo["goal"], mask)
        if mask is not None and entry_clearance is not None and entry_clearance > conf.hand_clearance:
            goal = dataclasses.replace(goal, entry_inhibited=self.inhibited(scene, entry_clearance, conf.body,
                                                                            kappa=kappa, source=conf.body_source,
                                                                            palm=palm))
        t1 = time.perf_counter()
        with self.scratch.take() as scratch:
            res = mode.plan(self.graph, start, goal, conf, scratch, record)
            res, goal = mode.replan(self, res, start, goal, conf, scratch, record)
        t2 = time.perf_counter()
        r0 = int(res.neurons[0])
        rows = self.row(res.neurons)
        states = self.model.decoded[rows].astype(np.float64)
        q_path = states[:, features.CMD_Q]
        if start_joints is not None:
            q_path = np.vstack([np.asarray(start_joints, np.float64)[None], q_path])
        elif start_state is not None:
            q_path = np.vstack([np.asarray(start_state, np.float64)[None, features.Q], q_path])
        lo, hi = arm.LIMITS[:5, 0], arm.LIMITS[:5, 1]
        sigma = float(conf.smooth_sigma) if (conf.smooth and mode.smooths) else 0.0
        if mask is not None and sigma > 0 and conf.smooth_check and (final or res.reached):
            q_exec, sigma = clear_smoothed(q_path, sigma, lo, hi,
                                           lambda q: entry.path_is_clear(q, self.posture_neurons, mask))
        else:
            q_exec = np.clip(smooth_path(q_path, sigma) if sigma > 0 else q_path, lo, hi)
        u, cmd = time_law(q_exec, self.dt, self.min_duration)
        # predicted sensation along the same time law (the start prefix maps to the first neuron)
        hand_path = self.model.hand[rows].astype(np.float64)
        if q_path.shape[0] == len(rows) + 1:
            hand_path = np.vstack([hand_path[:1], hand_path])
        pred = along_path(u, hand_path)
        t3 = time.perf_counter()
        return ReachPlan(reached=res.reached, reason=res.reason, steps=res.steps, neurons=res.neurons,
                         path_states=states, path_latent=self.model.W[res.neurons, 1:].astype(np.float64),
                         planned_q=q_exec, commands=cmd, predicted_hand=pred, start_neuron=r0,
                         goal_neurons=goal.neurons, mode=conf.mode,
                         timing_ms=dict(goal=1e3 * (t1 - t0), plan=1e3 * (t2 - t1), decode=1e3 * (t3 - t2),
                                        total=1e3 * (t3 - t0)), result=res,
                         inhibited=mask, entry_rad=res.entry_rad,
                         clearance=float(conf.hand_clearance) if mask is not None else None,
                         error_kappa=float(kappa) if mask is not None else None,
                         smooth_sigma=sigma if len(q_path) >= 3 else 0.0)
