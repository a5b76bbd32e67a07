"""The router killed and restarted (issue 15): once during a babbling run, once between plans.
Every service's client session reconnects by itself (zenoh clients retry their router); the
babbling run completes with no episode lost or twice (its dataset equals a run of its seed alone),
and the planner answers again, the same plan. Says how many seconds each took."""

from __future__ import annotations

import shutil
import signal
import threading
import time

import numpy as np

from conftest import Procs, free_port
from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import NoReply, call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import codec, keys

RUN = {"episodes": 60, "starts": 8, "seed": 41, "kind": "train"}
PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": [0.3, -0.3, 0.2, 0.8, 0.3]}, "record": False}


def until_answers(session, key, msg, timeout=60.0):
    """Seconds until ``key`` answers ``msg``, and the reply."""
    t0 = time.monotonic()
    while True:
        try:
            return time.monotonic() - t0, call(session, key, msg, timeout=5)
        except (NoReply, codec.RemoteError):
            if time.monotonic() - t0 > timeout:
                raise
            time.sleep(0.2)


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
            wait_alive(s, [("sim", "0"), ("sim", "1"), ("babbler", "0"), ("planner", "0")], timeout=90)
            want = call(s, keys.PLANNER_PLAN, PLAN, timeout=30)["neurons"].tolist()
            started = threading.Event()
            sub = s.declare_subscriber(keys.BABBLER_PROGRESS, lambda _: started.set())
            threading.Thread(target=lambda: _quiet(call, s, keys.BABBLER_RUN, RUN, 600), daemon=True).start()
            assert started.wait(60), "the run did not start"
            procs.kill("router", signal.SIGKILL)  # mid-run: not all of it is on disk yet
            stored = len(list((home / "data" / RunParams("train", 60, 8, 41).name() / "episodes").glob("ep-*.npz")))
            assert stored < RUN["episodes"], "the run was over before the router went"
            time.sleep(2.0)
            procs.start("router", "reach.services.router")
            # the same request again: it resumes the run if it still goes on, or returns the stored dataset
            back_s, out = until_answers(s, keys.BABBLER_RUN, RUN, timeout=120)
            deadline = time.monotonic() + 300
            while out["episodes"] < RUN["episodes"] and time.monotonic() < deadline:
                time.sleep(1)
                out = call(s, keys.BABBLER_RUN, RUN, timeout=600)
            sub.undeclare()
            got = DatasetStore(home, out["dataset"]).load(verify=True)
            alone = DatasetStore(tmp_path / "alone", run_local(cfg, tmp_path / "alone",
                                                               RunParams("train", 60, 8, 41)).dataset).load()
            for k, v in alone.arrays().items():
                np.testing.assert_array_equal(got.arrays()[k], v, err_msg=k)
            procs.kill("router", signal.SIGKILL)  # between plans
            time.sleep(2.0)
            procs.start("router", "reach.services.router")
            plan_s, p = until_answers(s, keys.PLANNER_PLAN, PLAN, timeout=120)
            assert p["neurons"].tolist() == want
            print(f"\nrouter restarts: babbler answered again {back_s:.1f} s after the restart, planner {plan_s:.1f} s")
            for name in ("sim-0", "sim-1", "babbler", "planner"):
                assert procs.procs[name].poll() is None, f"{name} died"
    finally:
        procs.stop_all()


def _quiet(fn, *args):
    try:
        fn(*args)
    except Exception:  # the first run's query dies with the router; the run itself goes on
        pass
