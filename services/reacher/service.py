"""The reacher service: live closed-loop reaches on a streaming sim, goals set from outside.

    reach/reacher/goal    {target: [x, y, z]} (chest frame, m) starts a reach on sim 0 (or ``sim``),
                          or changes its goal while it runs; {stop: true} removes the goal;
                          optional ``params`` (plan), ``corrections`` (a submovement budget, 0: none)
                          -> {accepted: true, reach: n}
                          errors as the planner's: unreachable, bad_request, no_model, no_sim
    reach/reacher/status  published every control step while a goal is set and once at its end:
                          {reach, phase: moving|stopping|settling|correcting|arrived|stopped|failed,
                           distance_m, hand, target, neuron, submovements, moves, step, reason?,
                           event? (goal | stop: the step a goal event took effect), late (commands
                           that missed their control step), loop_ms (sensed state -> command sent, ms,
                           of each command since the last status: usually one), loop_ms_p99 (over
                           the last 200), first_ms (the reach's first command, its goal's
                           spreading included)}

It uses the map only (shared/planning/live.py): no FK, no IK; ``distance_m`` is what the robot
sees, the hand the sim streams against the target. The loop runs on a thread of its own, fed by the
sim's ``reach/sim/<id>/state`` and sending ``reach/sim/<id>/command`` (services/reacher/body.py),
so the goal query answers at once. It reloads the model when the learner announces one.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from typing import Any

import numpy as np

from reach.services.common import store, viz
from reach.services.common.service import Port, Service
from reach.services.common.supervise import home_dir
from reach.services.common.zenoh_io import NoReply
from reach.services.planner.service import PARAMS, PlanError
from reach.services.reacher.body import NoState, StreamBody
from reach.services.reacher.view import LiveView
from reach.shared import config
from reach.shared.planning import closed_loop, goals
from reach.shared.planning.live import Body, Goal, LiveReach
from reach.shared.wire import codec, keys

GOAL = codec.Schema(optional={"target": codec.Array((3,)), "stop": codec.Scalar(bool), "sim": codec.Scalar(int, lo=0),
                              "params": PARAMS, "corrections": codec.Scalar(int, lo=0, hi=50)})


class ReacherService(Service):
    name = "reacher"
    description = "live closed-loop reaches on a streaming sim; goals set, changed and removed from outside"
    torch_threads = 1

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        return {keys.REACHER_GOAL: (GOAL, "goal")}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        return {keys.REACHER_STATUS: "{reach, phase, distance_m, neuron, submovements, ...} every control step "
                                     "while a goal is set, and once at the end",
                keys.sim("<id>", "command"): "{q, qd, seq, from} one per control step while reaching"}

    @classmethod
    def subscribes(cls, instance: str) -> dict[str, str]:
        return {keys.LEARNER_ANNOUNCE: "on_announce", "reach/sim/*/state": "on_state"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.home = home_dir(cfg)
        self.live: LiveReach | None = None
        self.lock = threading.Lock()
        self.events: list[Goal] = []  # goal events for the running reach, newest last
        self.thread: threading.Thread | None = None
        self.sim_id: int | None = None
        self.bodies: dict[str, StreamBody] = {}  # by sim id
        self.n = 0
        self.view_tried, self._view = False, None

    def close(self) -> None:
        """Flush the rerun recording."""
        if self._view is not None:
            self._view.close()

    # -- the model -----------------------------------------------------------------------------
    def load(self, version: str | None = None) -> None:
        from reach.shared.planning.reach_planner import ReachPlanner
        try:
            m = store.load_model(self.home, version)
        except FileNotFoundError:
            return
        c = self.cfg
        self.live = LiveReach(ReachPlanner(m, c.task.dt), c.plan, c.loop, c.correct, c.task.dt)
        closed_loop.prepare(self.live.p)
        self.log.info("model %s loaded", m.version)

    def on_announce(self, msg: dict[str, Any]) -> None:
        # anyone may publish here: a version that is no plain name never becomes a path
        self.load(store.check_name(msg.get("version"), "version"))

    # -- the sims ------------------------------------------------------------------------------
    def body(self, sim: int) -> StreamBody:
        b = self.bodies.get(str(sim))
        if b is None:
            b = self.bodies[str(sim)] = StreamBody(
                lambda msg: self.port.publish(keys.sim(sim, "command"), msg),
                lambda: self.port.call(keys.sim(sim, "state"), {}, timeout=2.0), self.cfg.task.dt)
        return b

    def on_state(self, msg: dict[str, Any]) -> None:
        b = self.bodies.get(str(msg.get("sim", "")))
        if b is not None:
            b.on_state(msg)

    # -- handlers ------------------------------------------------------------------------------
    def goal(self, req: dict[str, Any]) -> dict[str, Any]:
        if ("target" in req) == bool(req.get("stop")):
            raise codec.MessageError("target", "give a target [x, y, z] or stop: true, not both or neither")
        with self.lock:
            running = self.thread is not None and self.thread.is_alive()
            if req.get("stop"):
                if running:
                    self.events.append(Goal(None))
                return dict(accepted=running, reach=self.n)
            if self.live is None:
                self.load()
            if self.live is None:
                raise PlanError("no_model", "no model loaded: run `reach learn` first")
            target = req["target"]
            conf = dataclasses.replace(self.cfg.plan, **req.get("params", {}))
            try:
                self.live.p.goal_of_target(target, conf)
            except goals.Unreachable as e:
                raise PlanError("unreachable", str(e), "target") from None
            sim = int(req.get("sim", 0))
            if running:
                if sim != self.sim_id:
                    raise codec.MessageError("sim", f"a reach is running on sim {self.sim_id}: stop it first")
                self.events.append(Goal(np.asarray(target, np.float64)))
                return dict(accepted=True, reach=self.n)
            body = self.body(sim)
            try:
                body.begin()
            except NoReply:
                self.bodies.pop(str(sim), None)  # a sim that never answered leaves nothing behind
                raise PlanError("no_sim", f"sim {sim} does not answer", "sim") from None
            self.n += 1
            self.events, self.sim_id = [], sim
            budget = req.get("corrections", self.cfg.correct.budget)
            # a request's settings on the loaded model: the Corrector's tree is not rebuilt (~0.25 s)
            live = self.live.with_conf(conf, dataclasses.replace(self.cfg.correct, budget=budget))
            self.thread = threading.Thread(target=self._reach, args=(live, body, np.asarray(target), self.n),
                                           daemon=True, name=f"reach-{self.n}")
            self.thread.start()
            return dict(accepted=True, reach=self.n)

    @staticmethod
    def _show(view: LiveView, live: LiveReach, st: dict[str, Any], shown: dict[str, Any], n: int) -> None:
        m, r = live.p.model, live.reacher
        if r is not None and r.loop.has_goal and r.active is not shown["goal"]:
            shown["goal"] = r.active  # a new goal's activity: a new array
            view.front(m, r.active, r.loop.wave_of(r.active), n)
        nh = None
        if st.get("neuron") is not None:
            nh = m.hand[live.p.row([int(st["neuron"])])[0]]
        view.step(st, nh)

    def _poll(self) -> Goal | None:
        with self.lock:
            if not self.events:
                return None
            ev = self.events[-1]  # the newest goal wins
            self.events.clear()
            return ev

    def view(self) -> LiveView | None:
        """The rerun view, made at the first reach (the proxy is up by then); None when off."""
        if not self.view_tried:
            self.view_tried = True
            try:
                rec = viz.Recorder.from_env(f"reacher-{time.strftime('%Y%m%d-%H%M%S')}")
                self._view = LiveView(rec) if rec is not None else None
            except Exception as e:  # never let visualisation break reaching
                self.log.warning("rerun recorder not started: %s", e)
        return self._view

    def _reach(self, live: LiveReach, body: StreamBody, target: np.ndarray, n: int) -> None:
        view = self.view()
        if view is not None:
            view.new_reach()
        shown = {"goal": None}  # the goal whose front the view shows

        told = {"n": body.n_timed}  # commands whose latency a status has carried

        def status(st: dict[str, Any]) -> None:
            lat = list(body.latency_ms)
            new = lat[len(lat) - min(len(lat), body.n_timed - told["n"]):]
            told["n"] = body.n_timed
            st.update(reach=n, sim=self.sim_id, late=body.late, first_ms=body.first_ms, loop_ms=new,
                      loop_ms_p99=float(np.percentile(lat[-200:], 99)) if lat else None)
            self.port.publish(keys.REACHER_STATUS, {k: v for k, v in st.items() if v is not None})
            if view is not None:
                self._show(view, live, st, shown, n)

        try:
            live.run(target, Body(body.sense, body.act), self._poll, status)
        except (NoState, RuntimeError) as e:
            self.log.warning("reach %d failed: %s", n, e)
            status(dict(phase="failed", reason=str(e)))
        except Exception as e:  # a bug: say so on the status key, keep serving
            self.log.exception("reach %d: internal error", n)
            status(dict(phase="failed", reason=f"internal: {type(e).__name__}: {e}"))
