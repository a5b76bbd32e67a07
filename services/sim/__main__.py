"""The sim service (python -m reach.services.sim --id N): one MuJoCo arm, answering over Zenoh.

    reach/sim/<id>/execute  {cmd: (T, 10) [q_cmd, qd_cmd] every task.dt, start?: (5,)}
                            -> {samples: (T, 23) a(t), hand: (T, 3) chest frame, t: (T,),
                                final_q: (5,), final_hand: (3,), wall_s}
    reach/sim/<id>/fk       {q: (5,) or (K, 5)} -> {hand: (K, 3)}
    reach/sim/<id>/reset    {q?: (5,)} -> state
    reach/sim/<id>/state    {} -> {t, q, qd, hand, hand_head}
    reach/sim/<id>/stream   published while executing: {k, t, a, hand}
"""

from __future__ import annotations


import numpy as np

from reach.services.common.cli_args import service_main
from reach.services.common.zenoh_io import Service
from reach.shared.wire import codec, keys
from reach.shared.body.sim import Sim

EXECUTE = codec.Schema(required={"cmd": codec.Array((None, 10))}, optional={"start": codec.Array((5,))})
FK = codec.Schema(required={"q": codec.Any_()})
RESET = codec.Schema(optional={"q": codec.Array((5,))})
STATE = codec.Schema()


def _state_msg(s) -> dict:
    return dict(t=float(s.time), q=s.q, qd=s.qd, hand=s.hand, hand_head=s.hand_head)


def build(cfg, sim_id: int) -> Service:
    sim = Sim(cfg)
    sim.reset()
    svc = Service(cfg, "sim", sim_id)
    stream_key = keys.sim(sim_id, "stream")

    def execute(req: dict) -> dict:
        def on_sample(k: int, a: np.ndarray) -> None:
            svc.publish(stream_key, {"k": k, "a": a}, reliable=False)

        return sim.execute(req["cmd"], start=req.get("start"), on_sample=on_sample).as_dict()

    def fk(req: dict) -> dict:
        # one configuration (5,) or a batch (K, 5)
        try:
            one = np.ndim(req["q"]) == 1
        except ValueError:
            one = False
        q = codec.Array((5,) if one else (None, 5)).check(req["q"], "q")
        return dict(hand=sim.fk(q))

    svc.handle(keys.sim(sim_id, "execute"), EXECUTE, execute)
    svc.handle(keys.sim(sim_id, "fk"), FK, fk)
    svc.handle(keys.sim(sim_id, "reset"), RESET, lambda r: _state_msg(sim.reset(r.get("q"))))
    svc.handle(keys.sim(sim_id, "state"), STATE, lambda r: _state_msg(sim.state()))
    return svc


def main() -> None:
    service_main("sim", "one MuJoCo arm over Zenoh", build, instance_arg=True)

if __name__ == "__main__":
    main()
