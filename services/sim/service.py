"""The sim service: one MuJoCo arm, answering over Zenoh.

    reach/sim/<id>/execute  {cmd: (T, 10) [q_cmd, qd_cmd] every task.dt, start?: (5,),
                             obstacles?: [{box: ...} | {sphere: ...} | {capsule: ...}], margin?: m}
                            -> {samples: (T, 23) a(t), hand: (T, 3) chest frame, t: (T,),
                                elbow_wrist: (T, 6) elbow and wrist in the head frame (m),
                                final_q: (5,), final_hand: (3,), wall_s
                                [, contacts, first_contact_s, max_penetration_m, contact_links]}
    reach/sim/<id>/fk       {q: (5,) or (K, 5)} -> {hand: (K, 3)}
    reach/sim/<id>/reset    {q?: (5,)} -> state
    reach/sim/<id>/state    {} -> {t, q, qd, hand, hand_head}
    reach/sim/<id>/stream   published while executing: {k, a}
    reach/sim/<id>/push     {dq: (5,) rad/s} -> {pushes}: a joint-velocity impulse now

Streamed control (shared/body/stream.py; config ``stream.clock``):
    reach/sim/<id>/command  subscribed: {q: (5,), qd: (5,), seq?: int, from?: (10,)} the motor state
                            at the end of the next control step; the newest wins
    reach/sim/<id>/state    published every control step: {sim, t, k, q, qd, hand, hand_head, a (23,),
                            cmd_seq, holding, rejected, rejected_count, pushes, missed}
On the ``realtime`` clock (what ``reach up`` starts) a control step passes every task.dt of wall
time; ``missed`` counts the steps that finished after their deadline. On ``lockstep`` one step
runs per command received (deterministic, as fast as the CPU allows: for evaluation and tests).
``off``: no streaming. A batch ``execute`` or ``reset`` takes the sim out of the stream for its
duration; afterwards the arm holds where that left it.

With ``obstacles`` (shared/wire/obstacles.py) that one execution runs in a scene with them (the
sim goes back to the arm alone afterwards) and the reply adds the contact report: ``contacts``
the control steps with an arm-obstacle contact, ``first_contact_s``, ``max_penetration_m``,
``contact_links`` (shared/body/sim.py, Execution). Without the field nothing changes.
"""

from __future__ import annotations

from typing import Any

import threading
import time

import numpy as np

from reach.services.common.service import Port, Service
from reach.shared import config
from reach.shared.body.sim import CommandError, Sim, SimState
from reach.shared.body.stream import SimStream
from reach.shared.wire import codec, keys, obstacles

EXECUTE = codec.Schema(required={"cmd": codec.Array((None, 10))},
                       optional={"start": codec.Array((5,)), "obstacles": obstacles.OBSTACLES,
                                 "margin": obstacles.MARGIN})
FK = codec.Schema(required={"q": codec.Any_()})
RESET = codec.Schema(optional={"q": codec.Array((5,))})
STATE = codec.Schema()
PUSH = codec.Schema(optional={"dq": codec.Array((5,)), "force": codec.Array((3,)),
                              "duration_s": codec.Scalar(float, lo=0.0, lo_open=True)})
COMMAND = codec.Schema(required={"q": codec.Array((5,)), "qd": codec.Array((5,))},
                       optional={"seq": codec.Scalar(int), "from": codec.Array((10,))})


def state_msg(s: SimState) -> dict[str, Any]:
    """A SimState as a message map: t (s), q, qd (5,) rad, rad/s; hand, hand_head (3,) m."""
    return dict(t=float(s.time), q=s.q, qd=s.qd, hand=s.hand, hand_head=s.hand_head)


class SimService(Service):
    name = "sim"
    description = "one MuJoCo arm over Zenoh"
    per_sim = True

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        return {keys.sim(instance, "execute"): (EXECUTE, "execute"), keys.sim(instance, "fk"): (FK, "fk"),
                keys.sim(instance, "reset"): (RESET, "reset"), keys.sim(instance, "state"): (STATE, "state"),
                keys.sim(instance, "push"): (PUSH, "push")}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        return {keys.sim(instance, "stream"): "{k, a: (23,)} each sample while executing (telemetry, may drop)",
                keys.sim(instance, "state"): "{t, k, q, qd, hand, a: (23,), cmd_seq, holding, rejected, missed} "
                                             "every control step (stream.clock realtime | lockstep)"}

    @classmethod
    def subscribes(cls, instance: str) -> dict[str, str]:
        return {keys.sim(instance, "command"): "on_command"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.sim = Sim(cfg)
        self.sim.reset()
        self.stream_key = keys.sim(self.instance, "stream")
        self.state_key = keys.sim(self.instance, "state")
        self.clock = cfg.stream.clock
        self.streamer = SimStream(self.sim, cfg.stream)
        self.lock = self.streamer.lock  # one caller of the Sim at a time: handlers and the clock
        self.missed = 0
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None

    # -- the stream ----------------------------------------------------------------------------
    def start(self) -> None:
        if self.clock == "realtime":
            self._ticker = threading.Thread(target=self._realtime, daemon=True, name=f"sim-{self.instance}-clock")
            self._ticker.start()

    def close(self) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(timeout=2.0)

    def _publish_step(self) -> None:
        st = self.streamer.step()
        st["missed"], st["sim"] = self.missed, self.instance
        self.port.publish(self.state_key, st, reliable=False)  # latest wins: a late state is worthless

    def _realtime(self) -> None:
        """One control step every task.dt of wall time. A step that ends after the next one is due
        is a missed deadline (counted); the clock then skips ahead instead of bursting."""
        dt = self.sim.dt
        due = time.perf_counter()
        while not self._stop.is_set():
            due += dt
            pause = due - time.perf_counter()
            if pause > 0:
                self._stop.wait(pause)
            try:
                self._publish_step()
            except Exception as e:  # the session closing under us at shutdown, or a bug
                if self._stop.is_set():
                    return
                self.log.exception("stream step failed: %s", e)
            late = time.perf_counter() - due
            if late > dt:
                self.missed += 1
                due += dt * int(late // dt)

    def on_command(self, msg: dict[str, Any]) -> None:
        """A streamed command; a bad one is reported in the next state's ``rejected``."""
        try:
            c = COMMAND.check(msg)
            self.streamer.command(np.r_[c["q"], c["qd"]], c.get("seq", 0), c.get("from"))
        except (codec.MessageError, CommandError) as e:
            self.streamer.refuse(str(e))
        if self.clock == "lockstep":  # one control step per command, refused ones included
            self._publish_step()

    def push(self, req: dict[str, Any]) -> dict[str, Any]:
        """{dq (5,)}: a joint-velocity impulse now; {force (3,) N, duration_s}: a force on the hand
        (chest frame) for that long."""
        if ("dq" in req) == ("force" in req):
            raise codec.MessageError("dq", "give dq (5,) rad/s, or force (3,) N with duration_s, not both or neither")
        if "dq" in req:
            self.streamer.push(req["dq"])
        else:
            if "duration_s" not in req:
                raise codec.MessageError("duration_s", "a force push needs duration_s (s)")
            self.streamer.push_force(req["force"], req["duration_s"])
        return dict(pushes=self.streamer.pushes)

    # -- batch queries -------------------------------------------------------------------------
    def execute(self, req: dict[str, Any]) -> dict[str, Any]:
        with self.lock:
            self.streamer.resync()  # a force push still acting must not act on a batch execute
            try:
                return self._execute(req)
            finally:
                self.streamer.resync()

    def _execute(self, req: dict[str, Any]) -> dict[str, Any]:
        def on_sample(k: int, a: np.ndarray) -> None:
            self.port.publish(self.stream_key, {"k": k, "a": a}, reliable=False)

        scene = obstacles.scene_of(req)
        if scene is None:
            return self.sim.execute(req["cmd"], start=req.get("start"), on_sample=on_sample).as_dict()
        ex = self.sim.execute_in(scene, req["cmd"], start=req.get("start"), on_sample=on_sample)  # that execution only
        return {**ex.as_dict(), **ex.contact_report()}

    def fk(self, req: dict[str, Any]) -> dict[str, Any]:
        # one configuration (5,) or a batch (K, 5)
        try:
            one = np.ndim(req["q"]) == 1
        except ValueError:
            one = False
        q = codec.Array((5,) if one else (None, 5)).check(req["q"], "q")
        with self.lock:
            return dict(hand=self.sim.fk(q))

    def reset(self, req: dict[str, Any]) -> dict[str, Any]:
        with self.lock:
            out = state_msg(self.sim.reset(req.get("q")))
            self.streamer.resync()
            return out

    def state(self, req: dict[str, Any]) -> dict[str, Any]:
        with self.lock:
            s = self.sim.state()
            a = np.r_[self.streamer.in_force, s.q, s.qd, s.hand_head]
            return {**state_msg(s), "a": a, "k": self.streamer.steps}
