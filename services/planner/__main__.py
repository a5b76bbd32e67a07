"""The planner service (python -m reach.services.planner): plans reaches with the current model.

    reach/planner/plan    {goal: {target: [x, y, z]} | {state: (23,)},
                           start?: {joints: (5,)} | {state: (23,)}   (default: sim 0's current state),
                           params?: {mode, eta_B, tau_B, lam, max_step, spread_per_step, goal_radius, ...},
                           execute?: bool, sim?: int, record?: bool (default true: log to rerun when on)}
                          -> {reached, reason, steps, neurons (L,), commands (T, 10), predicted_hand (T, 3),
                              model, timing_ms, start_neuron, n_goal_neurons, mode,
                              path_q (L, 5) the joint path commanded, one point per neuron, path_latent (L, d) the path in A'
                              [, executed_hand (T, 3), final_hand (3,), distance_m]}
    reach/planner/status  {} -> {model, n_neurons, n_connected, n_synapses}
Vectors may be plain msgpack arrays. Errors: bad_request, no_model, unreachable, no_sim.
It reloads the model whenever the learner announces a new one.
With a rerun recorder (REACH_RERUN_DIR / REACH_RERUN_PROXY, services/common/viz.py) each plan is
logged: beta over the map step by step, the goal region, the target, the planned and executed
hand paths, one ``plan`` per request; without one, planning records nothing extra.
"""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np

from reach.services.common import store, viz
from reach.services.common.cli_args import service_main
from reach.services.common.supervise import home_dir
from reach.services.common.zenoh_io import NoReply, Service, call
from reach.shared.wire import codec, keys
from reach.shared import config
from reach.shared.body import features
from reach.shared.planning import goals

PARAMS = codec.schema_of(config.PlanConf)  # every PlanConf field, with its choices and bounds
GOAL = codec.Schema(optional={"target": codec.Array((3,)), "state": codec.Array((features.DIM,))}, one_of=("target", "state"))
START = codec.Schema(optional={"joints": codec.Array((5,)), "state": codec.Array((features.DIM,))}, one_of=("joints", "state"))
PLAN = codec.Schema(required={"goal": GOAL}, optional={"start": START, "params": PARAMS, "execute": codec.Scalar(bool),
                                                       "sim": codec.Scalar(int, lo=0), "record": codec.Scalar(bool)})
STATUS = codec.Schema()


class PlanError(ValueError):
    def __init__(self, code: str, message: str, field: str = ""):
        super().__init__(message)
        self.code, self.field = code, field


def build(cfg: config.Config) -> Service:
    from reach.shared.planning.reach_planner import ReachPlanner
    svc = Service(cfg, "planner")
    home = home_dir(cfg)
    state = {"planner": None, "rec": None, "rec_tried": False, "rec_pool": None}
    rec_slots = threading.BoundedSemaphore(4)  # plans waiting to be logged, at most

    def load(version: str | None = None) -> None:
        try:
            m = store.load_model(home, version)
        except FileNotFoundError:
            return
        state["planner"] = ReachPlanner(m, cfg.task.dt)
        svc.log.info("model %s loaded: %d neurons, %d connected, %d synapses", m.version, m.n_neurons,
                     len(m.connected), m.n_synapses)

    def planner() -> ReachPlanner:
        if state["planner"] is None:
            load()
        if state["planner"] is None:
            raise PlanError("no_model", "no model loaded: run `reach learn` first")
        return state["planner"]

    def recorder() -> viz.Recorder | None:
        """The rerun recorder, made at the first plan (the proxy is up by then); None when off.
        Plans are logged on a thread of their own, so the reply never waits for rerun; when it
        falls behind by more than a few plans, further plans go unlogged until it catches up."""
        if not state["rec_tried"]:
            state["rec_tried"] = True
            try:
                state["rec"] = viz.Recorder.from_env(f"planner-{time.strftime('%Y%m%d-%H%M%S')}")
            except Exception as e:  # never let visualisation break planning
                svc.log.warning("rerun recorder not started: %s", e)
            if state["rec"] is not None:
                from concurrent.futures import ThreadPoolExecutor
                state["rec_pool"] = ThreadPoolExecutor(1, thread_name_prefix="planner-rerun")
        return state["rec"]

    def log_plan(rec: viz.Recorder, *args) -> None:
        try:
            t0 = time.perf_counter()
            rec.plan(*args)
            svc.log.debug("rerun: plan logged in %.1f ms", 1e3 * (time.perf_counter() - t0))
        except Exception as e:
            svc.log.warning("rerun logging failed: %s", e)
        finally:
            rec_slots.release()

    def close_recorder() -> None:
        if state["rec"] is not None:
            state["rec_pool"].shutdown(wait=True)
            state["rec"].close()
            state["rec"] = None

    def plan(req: dict) -> dict:
        p = planner()
        rec = recorder() if req.get("record", True) else None
        conf = dataclasses.replace(cfg.plan, **req.get("params", {}))
        sim = req.get("sim", 0)
        start = req.get("start")
        if start is None:
            try:
                st = call(svc.session, keys.sim(sim, "state"), {}, timeout=5.0)
            except NoReply:
                raise PlanError("no_sim", f"no start given and sim {sim} does not answer") from None
            start = {"joints": st["q"]}
        goal = req["goal"]
        try:
            rp = p.plan(conf, target=goal.get("target"), goal_state=goal.get("state"),
                        start_joints=start.get("joints"), start_state=start.get("state"), record=rec is not None)
        except goals.Unreachable as e:
            raise PlanError("unreachable", str(e), "goal.target") from None
        out = dict(reached=bool(rp.reached), reason=rp.reason, steps=int(rp.steps), neurons=rp.neurons.astype(np.int64),
                   commands=rp.commands, predicted_hand=rp.predicted_hand, model=p.model.version,
                   timing_ms=rp.timing_ms, start_neuron=int(rp.start_neuron), n_goal_neurons=int(len(rp.goal_neurons)),
                   mode=rp.mode, path_q=rp.planned_q, path_latent=rp.path_latent)
        if req.get("execute"):
            q0 = rp.commands[0, :5]
            try:
                ex = call(svc.session, keys.sim(sim, "execute"), {"cmd": rp.commands, "start": q0}, timeout=60.0)
            except NoReply:
                raise PlanError("no_sim", f"sim {sim} does not answer") from None
            out.update(executed_hand=ex["hand"], final_hand=ex["final_hand"])
            if "target" in goal:
                out["distance_m"] = float(np.linalg.norm(ex["final_hand"] - goal["target"]))
        if rec is not None:
            if rec_slots.acquire(blocking=False):
                state["rec_pool"].submit(log_plan, rec, p, rp, goal.get("target"), out.get("executed_hand"))
            else:
                svc.log.debug("rerun: logging behind, plan not logged")
        return out

    def status(req: dict) -> dict:
        p = state["planner"] or (load() or state["planner"])
        if p is None:
            return dict(model=None)
        m = p.model
        return dict(model=m.version, n_neurons=m.n_neurons, n_connected=int(len(m.connected)), n_synapses=m.n_synapses)

    svc.handle(keys.PLANNER_PLAN, PLAN, plan)
    svc.handle(keys.PLANNER_STATUS, STATUS, status)
    svc.subscribe(keys.LEARNER_ANNOUNCE, lambda m: load(m["version"]))
    svc.close_recorder = close_recorder  # main() flushes the recording at shutdown
    return svc


def main() -> None:
    service_main("planner", "plan reaches with the current model", build, torch_threads=1)

if __name__ == "__main__":
    main()
