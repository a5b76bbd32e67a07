"""The router killed and restarted (issue 15): once during a babbling run, once while a client
plans (tests/fault_router.py; benchmarks/campaign_router_restart.py does it several times).
Every service's client session reconnects by itself (zenoh clients retry their router); the
babbling run completes with no episode lost or twice (its dataset equals a run of its seed alone),
and the planner answers again, the same plan. Says how many seconds each took."""

from __future__ import annotations

import shutil

import numpy as np

import fault_router as R
from conftest import Procs, free_port
from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import keys

RUN = {"episodes": 60, "starts": 8, "seed": 41, "kind": "train"}


def test_services_reconnect_after_the_router_restarts(tmp_path, tiny_models):
    procs = Procs(tmp_path, free_port())
    home = procs.tmp / "home"
    shutil.copytree(tiny_models, home / "models")
    procs.start("router", "reach.services.router")
    try:
        for sim in ("0", "1"):
            procs.start(f"sim-{sim}", "reach.services.sim", "--id", sim)
        procs.start("babbler", "reach.services.babbler")
        procs.start("planner", "reach.services.planner")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=-1) as s:  # the test's own session reconnects too
            wait_alive(s, R.SERVICES, timeout=90)
            want = call(s, keys.PLANNER_PLAN, R.PLAN, timeout=30)["neurons"].tolist()
            b = R.babble_through(procs, cfg, s, home, RUN, at=[1])
            assert b.stored_at[0] < RUN["episodes"], "the run was over before the router went"
            assert sorted(b.reconnect_s[0]) == sorted(R.SERVICES)
            assert b.out["episodes"] == RUN["episodes"]
            got = DatasetStore(home, b.out["dataset"]).load(verify=True)
            alone = DatasetStore(tmp_path / "alone", run_local(cfg, tmp_path / "alone",
                                                               RunParams("train", 60, 8, 41)).dataset).load()
            for k, v in alone.arrays().items():
                np.testing.assert_array_equal(got.arrays()[k], v, err_msg=k)
            p = R.plan_through(procs, cfg, s, want, checks=3)
            assert p.correct_after == 3 and p.in_flight["ok"] >= 3 and p.in_flight["wrong"] == 0
            print(f"\nrouter restarts: services back after {b.reconnect_s[0]} s (babbling), "
                  f"{p.reconnect_s} s (planning); planner answered {p.answered_s:.1f} s after")
            for name in ("sim-0", "sim-1", "babbler", "planner"):
                assert procs.procs[name].poll() is None, f"{name} died"
    finally:
        procs.stop_all()
