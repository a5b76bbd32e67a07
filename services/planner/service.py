"""The planner service: plans reaches with the current model.

    reach/planner/plan    {goal: {target: [x, y, z]} | {state: (23,)},
                           start?: {joints: (5,)} | {state: (23,)}   (default: sim 0's current state;
                                   a state has 29 features for a model learned with ae.vision = arm),
                           params?: {mode, eta_B, tau_B, lam, max_step, spread_per_step, goal_radius, ...},
                           execute?: bool, sim?: int, record?: bool (default true: log to rerun when on),
                           obstacles?: [{box: ...} | {sphere: ...} | {capsule: ...}], margin?: m,
                           corrections?: int (with execute: a submovement budget, default 0),
                           model?: a stored version to plan with (default: the current one)}
                          -> {reached, reason, steps, neurons (L,), commands (T, 10), predicted_hand (T, 3),
                              model, timing_ms (ms: the plan's goal, plan, decode, total; served, also
                              queued and request_decode: services/common/service.py), start_neuron, n_goal_neurons, mode,
                              path_q (L, 5) the joint path commanded, one point per neuron, path_latent (L, d) the path in A'
                              [, executed_hand (T, 3), final_hand (3,), distance_m]
                              [, submovements, main_distance_m: with corrections]
                              [, n_inhibited, clearance_m, error_kappa, smooth_sigma with obstacles; contacts, contact_links when also executed]
                              [, entry_rad: the plan entered the map by a direct move this large (plan.entry)]}
    reach/planner/status  {} -> {model, n_neurons, n_connected, n_synapses}
With ``corrections`` > 0 and ``execute``, the executed move is followed by up to that many corrective
submovements planned from the map on the hand error the sim reports (shared/planning/corrections.py,
config [correct]); ``distance_m`` is then where the last one left the hand, ``main_distance_m``
where the move alone did, and ``executed_hand`` covers them all.
Vectors may be plain msgpack arrays. Errors: bad_request, no_model, unreachable, no_sim.
With ``obstacles`` (shared/wire/obstacles.py) the plan goes around them (inhibited neurons,
shared/planning/inhibition.py; default mode only), a target inside one plus the margin is a
bad_request naming ``obstacles``, and ``execute`` runs the plan in a sim scene with the same
obstacles: the reply adds ``contacts`` (control steps with an arm-obstacle contact) and
``contact_links``.
It reloads the model whenever the learner announces a new one.
With a rerun recorder (REACH_RERUN_DIR / REACH_RERUN_PROXY, services/common/viz.py) each plan is
logged: beta over the map step by step, the goal region, the target, the planned and executed
hand paths, one ``plan`` per request; without one, planning records nothing extra.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from reach.services.common import store, viz
from reach.services.common.service import Port, Service, request_timing
from reach.services.common.supervise import home_dir
from reach.services.common.zenoh_io import NoReply
from reach.shared import config
from reach.shared.errors import ReachError
from reach.shared.planning import goals
from reach.shared.wire import codec, keys, obstacles

if TYPE_CHECKING:
    from reach.shared.planning.reach_planner import ReachPlanner

PARAMS = codec.schema_of(config.PlanConf)  # every PlanConf field, with its choices and bounds
# a state's width is the model's (23, or 29 with ae.vision = arm): ReachPlanner.plan checks it
GOAL = codec.Schema(optional={"target": codec.Array((3,)), "state": codec.Array((None,))}, one_of=("target", "state"))
START = codec.Schema(optional={"joints": codec.Array((5,)), "state": codec.Array((None,))}, one_of=("joints", "state"))
PLAN = codec.Schema(required={"goal": GOAL}, optional={"start": START, "params": PARAMS, "execute": codec.Scalar(bool),
                                                       "sim": codec.Scalar(int, lo=0), "record": codec.Scalar(bool),
                                                       "obstacles": obstacles.OBSTACLES, "margin": obstacles.MARGIN,
                                                       "corrections": codec.Scalar(int, lo=0, hi=50),
                                                       "model": codec.Scalar(str)})
STATUS = codec.Schema()

REC_BACKLOG = 4  # plans waiting to be logged to rerun, at most


class PlanError(ReachError):
    """A plan request that cannot be served: code no_model, no_sim or unreachable."""

    def __init__(self, code: str, message: str, field: str = ""):
        super().__init__(message, field=field, code=code)


class PlannerService(Service):
    name = "planner"
    description = "plan reaches with the current model"
    torch_threads = 1
    # independent plans run side by side: each takes its own Scratch from the ReachPlanner's pool,
    # and a plan keeps the ReachPlanner it started with when a new model is loaded meanwhile
    workers = 4

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        return {keys.PLANNER_PLAN: (PLAN, "plan"), keys.PLANNER_STATUS: (STATUS, "status")}

    @classmethod
    def subscribes(cls, instance: str) -> dict[str, str]:
        return {keys.LEARNER_ANNOUNCE: "on_announce"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.home = home_dir(cfg)
        self.planner: ReachPlanner | None = None
        self.pin: ReachPlanner | None = None  # the model a request named, when not the current one
        self.rec: viz.Recorder | None = None
        self.rec_tried = False
        self.rec_pool: ThreadPoolExecutor | None = None
        self.rec_slots = threading.BoundedSemaphore(REC_BACKLOG)
        self.corrector: tuple[str, Any] | None = None  # (model version, Corrector), built on first use
        self.lock = threading.Lock()  # the workers load the model and make the recorder once

    # -- the model ---------------------------------------------------------------------------

    def load(self, version: str | None = None) -> None:
        """Load ``version`` (default: CURRENT); keep the planner as it is when none is stored."""
        from reach.shared.planning.reach_planner import ReachPlanner
        try:
            m = store.load_model(self.home, version)
        except FileNotFoundError:
            return
        self.planner = ReachPlanner(m, self.cfg.task.dt)
        self.log.info("model %s loaded: %d neurons, %d connected, %d synapses", m.version, m.n_neurons,
                      len(m.connected), m.n_synapses)

    def current(self) -> "ReachPlanner":
        if self.planner is None:
            with self.lock:
                if self.planner is None:
                    self.load()
        if self.planner is None:
            raise PlanError("no_model", "no model loaded: run `reach learn` first")
        return self.planner

    def pinned(self, version: str) -> "ReachPlanner":
        """The planner of the stored model ``version``, current or not: a curious babbling run
        measures competence with the model it had learnt, whatever became CURRENT meanwhile (the
        last one named is kept loaded; a 2400-trajectory model takes seconds to load)."""
        from reach.shared.planning.reach_planner import ReachPlanner
        store.check_name(version, "model")
        cur = self.planner
        if cur is not None and cur.model.version == version:
            return cur
        with self.lock:
            if self.pin is None or self.pin.model.version != version:
                try:
                    m = store.load_model(self.home, version)
                except FileNotFoundError:
                    raise PlanError("no_model", f"model {version} is not stored", "model") from None
                self.pin = ReachPlanner(m, self.cfg.task.dt)
            return self.pin

    def on_announce(self, msg: dict[str, Any]) -> None:
        # anyone may publish here: a version that is no plain name never becomes a path
        self.load(store.check_name(msg.get("version"), "version"))

    # -- rerun -------------------------------------------------------------------------------

    def recorder(self) -> viz.Recorder | None:
        """The rerun recorder, made at the first plan (the proxy is up by then); None when off.
        Plans are logged on a thread of their own, so the reply never waits for rerun; when it
        falls behind by more than a few plans, further plans go unlogged until it catches up."""
        with self.lock:
            return self._recorder()

    def _recorder(self) -> viz.Recorder | None:
        if not self.rec_tried:
            self.rec_tried = True
            try:
                self.rec = viz.Recorder.from_env(f"planner-{time.strftime('%Y%m%d-%H%M%S')}")
            except Exception as e:  # never let visualisation break planning
                self.log.warning("rerun recorder not started: %s", e)
            if self.rec is not None:
                self.rec_pool = ThreadPoolExecutor(1, thread_name_prefix="planner-rerun")
        return self.rec

    def _log_plan(self, rec: viz.Recorder, *args: Any) -> None:
        try:
            t0 = time.perf_counter()
            rec.plan(*args)
            self.log.debug("rerun: plan logged in %.1f ms", 1e3 * (time.perf_counter() - t0))
        except Exception as e:
            self.log.warning("rerun logging failed: %s", e)
        finally:
            self.rec_slots.release()

    def close(self) -> None:
        """Flush the recording: wait for the plans still being logged."""
        if self.rec is not None:
            self.rec_pool.shutdown(wait=True)
            self.rec.close()
            self.rec = None

    # -- handlers ----------------------------------------------------------------------------

    def plan(self, req: dict[str, Any]) -> dict[str, Any]:
        p = self.pinned(req["model"]) if "model" in req else self.current()
        rec = self.recorder() if req.get("record", True) else None
        conf = dataclasses.replace(self.cfg.plan, **req.get("params", {}))
        sim = req.get("sim", 0)
        start = req.get("start")
        if start is None:
            try:
                st = self.port.call(keys.sim(sim, "state"), {}, timeout=5.0)
            except NoReply:
                raise PlanError("no_sim", f"no start given and sim {sim} does not answer") from None
            start = {"joints": st["q"]}
        goal = req["goal"]
        scene = obstacles.scene_of(req)
        try:
            rp = p.plan(conf, target=goal.get("target"), goal_state=goal.get("state"),
                        start_joints=start.get("joints"), start_state=start.get("state"), record=rec is not None,
                        scene=scene)
        except goals.Unreachable as e:
            raise PlanError("unreachable", str(e), "goal.target") from None
        out = dict(reached=bool(rp.reached), reason=rp.reason, steps=int(rp.steps), neurons=rp.neurons.astype(np.int64),
                   commands=rp.commands, predicted_hand=rp.predicted_hand, model=p.model.version,
                   timing_ms={**rp.timing_ms, **request_timing()}, start_neuron=int(rp.start_neuron),
                   n_goal_neurons=int(len(rp.goal_neurons)),
                   mode=rp.mode, path_q=rp.planned_q, path_latent=rp.path_latent)
        if rp.entry_rad is not None:  # entered the map by a direct move (plan.entry)
            out["entry_rad"] = float(rp.entry_rad)
        if scene is not None:
            out["n_inhibited"] = 0 if rp.inhibited is None else int(rp.inhibited.sum())
            if rp.clearance is not None:  # the clearance (m) of the plan returned (plan.clearance_ladder)
                out["clearance_m"] = float(rp.clearance)
            if rp.error_kappa is not None:  # the multiple of each neuron's body error it was grown by (plan.error_ladder)
                out["error_kappa"] = float(rp.error_kappa)
            out["smooth_sigma"] = float(rp.smooth_sigma)  # the smoothing's width (neurons; plan.smooth_check narrows it)
        if req.get("execute"):
            q0 = rp.commands[0, :5]
            ex_req = {"cmd": rp.commands, "start": q0}
            if scene is not None:  # the sim executes in the same scene, for that execution
                ex_req.update(obstacles.wire(scene))
            try:
                ex = self.port.call(keys.sim(sim, "execute"), ex_req, timeout=60.0)
            except NoReply:
                raise PlanError("no_sim", f"sim {sim} does not answer") from None
            out.update(executed_hand=ex["hand"], final_hand=ex["final_hand"])
            if scene is not None:
                out.update(contacts=int(ex["contacts"]), contact_links=list(ex["contact_links"]))
            if "target" in goal:
                out["distance_m"] = float(np.linalg.norm(ex["final_hand"] - goal["target"]))
                if req.get("corrections"):
                    self._correct(p, out, ex, goal["target"], sim, int(req["corrections"]))
        if rec is not None:
            if self.rec_slots.acquire(blocking=False):
                self.rec_pool.submit(self._log_plan, rec, p, rp, goal.get("target"), out.get("executed_hand"), scene)
            else:
                self.log.debug("rerun: logging behind, plan not logged")
        return out

    def _correct(self, p: "ReachPlanner", out: dict[str, Any], ex: dict[str, Any], target: np.ndarray, sim: int,
                 budget: int) -> None:
        """Corrective submovements after the executed move, each one execute on the sim from where
        the arm rests (open loop between them, the seen hand between them)."""
        from reach.shared.planning.corrections import Corrector
        with self.lock:  # several workers: build it once per model; a built Corrector is read-only
            if self.corrector is None or self.corrector[0] != p.model.version:
                self.corrector = (p.model.version, Corrector(p.model, self.cfg.correct, self.cfg.task.dt))
            corr = self.corrector[1]
        hands = [ex["hand"]]

        def execute(cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            try:
                e = self.port.call(keys.sim(sim, "execute"), {"cmd": cmd, "start": cmd[0, :5]}, timeout=60.0)
            except NoReply:
                raise PlanError("no_sim", f"sim {sim} does not answer") from None
            hands.append(e["hand"])
            out["final_hand"] = e["final_hand"]
            return e["final_q"], e["final_hand"]

        conf = dataclasses.replace(corr.conf, budget=budget)
        tr = corr.with_conf(conf).run(ex["final_q"], ex["final_hand"], target, execute)
        out.update(main_distance_m=out["distance_m"], distance_m=float(tr.final_error_m), submovements=tr.n,
                   executed_hand=np.vstack(hands))

    def status(self, req: dict[str, Any]) -> dict[str, Any]:
        try:
            p = self.current()
        except PlanError:
            return dict(model=None)
        m = p.model
        return dict(model=m.version, n_neurons=m.n_neurons, n_connected=int(len(m.connected)), n_synapses=m.n_synapses)
