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
                c = F.cycle(s, procs, home, timeout=90)
                hits += c.kill.hit
                assert c.torn is None, c.torn  # every stored model whole
                assert c.served  # CURRENT, the planner's status and plan on a whole model, old or new
                assert c.cleared  # the new learner cleared the leftovers
            assert hits >= 1, "no kill came while a model was being written"
            out = call(s, keys.LEARNER_TRAIN, F.TRAIN, timeout=300)
            assert out["version"] in F.whole(home) and store.current_version(home) == out["version"]
    finally:
        procs.stop_all()
