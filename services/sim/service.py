"""The sim service: one MuJoCo arm, answering over Zenoh.

    reach/sim/<id>/execute  {cmd: (T, 10) [q_cmd, qd_cmd] every task.dt, start?: (5,),
                             obstacles?: [{box: ...} | {sphere: ...} | {capsule: ...}], margin?: m}
                            -> {samples: (T, 23) a(t), hand: (T, 3) chest frame, t: (T,),
                                final_q: (5,), final_hand: (3,), wall_s
                                [, contacts, first_contact_s, max_penetration_m, contact_links]}
    reach/sim/<id>/fk       {q: (5,) or (K, 5)} -> {hand: (K, 3)}
    reach/sim/<id>/reset    {q?: (5,)} -> state
    reach/sim/<id>/state    {} -> {t, q, qd, hand, hand_head}
    reach/sim/<id>/stream   published while executing: {k, a}

With ``obstacles`` (shared/wire/obstacles.py) that one execution runs in a scene with them (the
sim goes back to the arm alone afterwards) and the reply adds the contact report: ``contacts``
the control steps with an arm-obstacle contact, ``first_contact_s``, ``max_penetration_m``,
``contact_links`` (shared/body/sim.py, Execution). Without the field nothing changes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from reach.services.common.service import Port, Service
from reach.shared import config
from reach.shared.body.sim import Sim, SimState
from reach.shared.wire import codec, keys, obstacles

EXECUTE = codec.Schema(required={"cmd": codec.Array((None, 10))},
                       optional={"start": codec.Array((5,)), "obstacles": obstacles.OBSTACLES,
                                 "margin": obstacles.MARGIN})
FK = codec.Schema(required={"q": codec.Any_()})
RESET = codec.Schema(optional={"q": codec.Array((5,))})
STATE = codec.Schema()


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
                keys.sim(instance, "reset"): (RESET, "reset"), keys.sim(instance, "state"): (STATE, "state")}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        return {keys.sim(instance, "stream"): "{k, a: (23,)} each sample while executing (telemetry, may drop)"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.sim = Sim(cfg)
        self.sim.reset()
        self.stream_key = keys.sim(self.instance, "stream")

    def execute(self, req: dict[str, Any]) -> dict[str, Any]:
        def on_sample(k: int, a: np.ndarray) -> None:
            self.port.publish(self.stream_key, {"k": k, "a": a}, reliable=False)

        scene = obstacles.scene_of(req)
        if scene is None:
            return self.sim.execute(req["cmd"], start=req.get("start"), on_sample=on_sample).as_dict()
        own = self.sim.scene
        self.sim.set_scene(scene)
        try:
            ex = self.sim.execute(req["cmd"], start=req.get("start"), on_sample=on_sample)
        finally:
            self.sim.set_scene(own)  # the scene is the request's, for that execution only
        return {**ex.as_dict(), **ex.contact_report()}

    def fk(self, req: dict[str, Any]) -> dict[str, Any]:
        # one configuration (5,) or a batch (K, 5)
        try:
            one = np.ndim(req["q"]) == 1
        except ValueError:
            one = False
        q = codec.Array((5,) if one else (None, 5)).check(req["q"], "q")
        return dict(hand=self.sim.fk(q))

    def reset(self, req: dict[str, Any]) -> dict[str, Any]:
        return state_msg(self.sim.reset(req.get("q")))

    def state(self, req: dict[str, Any]) -> dict[str, Any]:
        return state_msg(self.sim.state())
