"""Load on the planner (issue 15's short version; benchmarks/campaign_load.py is the long one):
20 concurrent clients through the router, 10 plans each, every answer the one the planner gives
the same request alone, none failed."""

from __future__ import annotations

import shutil

import load_plans as L
from conftest import Procs, free_port
from reach.services.common.zenoh_io import open_session, wait_alive
from reach.shared import config


def test_concurrent_clients_get_the_answers_a_lone_client_gets(tmp_path, tiny_models):
    procs = Procs(tmp_path, free_port())
    try:
        procs.start("router", "reach.services.router")
        shutil.copytree(tiny_models, procs.tmp / "home" / "models")
        planner = procs.start("planner", "reach.services.planner")
        cfg = config.load(None, procs.sets)
        sessions = [open_session(cfg, connect_timeout_ms=10000) for _ in range(4)]
        try:
            wait_alive(sessions[0], [("planner", "0")], timeout=90)
            reqs = L.requests(cfg, 30)
            want = [L.answer(L.ask(sessions[0], r, 60)) for r in reqs]  # one by one
            # the tiny model covers part of the arc: load with the requests it plans for
            keep = [k for k, w in enumerate(want) if w[0] not in ("none", "error")]
            assert len(keep) >= 10, want
            reqs, want = [reqs[k] for k in keep], [want[k] for k in keep]
            load = L.run(sessions, reqs, want, clients=20, per_client=10, planner_pid=planner.pid)
            assert load.plans == 200 and load.failed == 0 and load.wrong == 0, load
            assert planner.poll() is None  # the same process served them all
        finally:
            for s in sessions:
                s.close()
    finally:
        procs.stop_all()
