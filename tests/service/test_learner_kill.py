"""The learner SIGKILLed while it writes a model, 3 times (benchmarks/campaign_learner_kill.py
does 10): no torn model is ever stored or loaded, the planner keeps serving a whole one, the
restarted learner clears the write's leftovers and the next `train` succeeds."""

from __future__ import annotations

import shutil

import fault_learner as F
from conftest import Procs, free_port
from reach.services.common import store
from reach.services.common.zenoh_io import call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import keys

PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": [0.3, -0.3, 0.2, 0.8, 0.3]}, "record": False}


def test_a_learner_killed_while_writing_leaves_no_torn_model(tmp_path, tiny_models):
    procs = Procs(tmp_path, free_port())
    home = procs.tmp / "home"
    shutil.copytree(tiny_models.parent, home, dirs_exist_ok=True)  # its dataset and first model
    try:
        procs.start("router", "reach.services.router")
        procs.start("planner", "reach.services.planner")
        procs.start("learner", "reach.services.learner")
        with open_session(config.load(None, procs.sets), connect_timeout_ms=10000) as s:
            wait_alive(s, [("planner", "0"), ("learner", "0")], timeout=90)
            hits = 0
            for _ in range(3):
                k = F.kill_while_writing(s, procs.procs["learner"].pid, home)
                procs.procs.pop("learner").wait(timeout=10)
                hits += k.hit
                versions = F.whole(home)  # every stored model whole
                assert k.current_after in versions  # CURRENT names a whole model, the old one or a new
                assert call(s, keys.PLANNER_STATUS, {}, timeout=30)["model"] in versions
                assert call(s, keys.PLANNER_PLAN, PLAN, timeout=30)["model"] in versions
                procs.start("learner", "reach.services.learner")  # as supervisord would
                wait_alive(s, [("learner", "0")], timeout=90)
                assert store.partial_models(home) == []  # the new learner cleared the leftovers
            assert hits >= 1, "no kill came while a model was being written"
            out = call(s, keys.LEARNER_TRAIN, F.TRAIN, timeout=300)
            assert out["version"] in F.whole(home) and store.current_version(home) == out["version"]
    finally:
        procs.stop_all()
