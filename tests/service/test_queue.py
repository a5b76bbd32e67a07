"""The bounded work queue (services/common/zenoh_io.py ``_Loop``): queries past the bound are
answered ``busy`` with a retry hint, subscriber messages keep flowing (the oldest dropped past
theirs), a flood of large requests does not grow a real sim's memory, the service answers
correctly afterwards, and the planner's concurrent answers are its serial ones."""

from __future__ import annotations

import shutil
import threading
import time

import numpy as np
import pytest

import flood as FL
from reach.client import Busy, Client
from reach.services.common.service import Service
from reach.services.common.zenoh_io import ZenohPort, _Loop, call, wait_alive
from reach.shared import config
from reach.shared.babbling import babble, task
from reach.shared.wire import codec, keys

HOLD_KEY = "reach/test/hold"
NOTE_KEY = "reach/test/note"


class Holder(Service):
    """A service whose one handler waits until the test lets it go: the queue's state is then
    known exactly, whatever the machine's speed."""

    name = "holder"

    def __init__(self, cfg, port, instance="0"):
        super().__init__(cfg, port, instance)
        self.entered, self.release = threading.Event(), threading.Event()
        self.notes: list[int] = []

    @classmethod
    def queryables(cls, instance):
        return {HOLD_KEY: (codec.Schema(optional={"n": codec.Scalar(int)}), "hold")}

    @classmethod
    def subscribes(cls, instance):
        return {NOTE_KEY: "note"}

    def hold(self, req):
        self.entered.set()
        self.release.wait(30)
        return {"n": req.get("n", 0)}

    def note(self, msg):
        self.notes.append(msg["i"])


def _until(cond, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.02)


def test_past_the_bound_queries_get_busy_and_subscriber_messages_drop_the_oldest(cfg, session):
    from reach.services.common.zenoh_io import open_session
    cfg = config.override(cfg, ["zenoh.queue_max=2", "zenoh.sub_queue_max=3", "zenoh.busy_retry_s=0.25"])
    stop = threading.Event()
    with open_session(cfg, connect_timeout_ms=10000) as svc_session:
        svc = Holder(cfg, ZenohPort(svc_session))
        loop = _Loop(svc, svc_session, stop, cfg.zenoh)
        loop.declare()
        worker = threading.Thread(target=loop.worker, daemon=True)
        worker.start()
        try:
            wait_alive(session, [("holder", "0")], timeout=20)
            first = session.get(HOLD_KEY, payload=codec.encode({"n": 1}), timeout=30)
            assert svc.entered.wait(20)  # the worker holds query 1: nothing else runs
            queued = [session.get(HOLD_KEY, payload=codec.encode({"n": n}), timeout=30) for n in (2, 3)]
            _until(lambda: len(loop.queries) == 2)
            with pytest.raises(codec.RemoteError) as e:  # the bound is reached: an answer at once
                call(session, HOLD_KEY, {"n": 4}, timeout=10)
            assert e.value.code == "busy" and e.value.retry_after_s == 0.25
            assert "zenoh.queue_max" in e.value.message and "retry in 0.25 s" in e.value.message
            with pytest.raises(Busy) as b:  # the client's error for it
                Client(cfg, session).call(HOLD_KEY, {"n": 5}, timeout=10)
            assert b.value.code == "busy" and b.value.retry_after_s == 0.25 and "busy" in str(b.value)
            pub = session.declare_publisher(NOTE_KEY)
            for i in range(8):  # never refused: past sub_queue_max the oldest go
                pub.put(codec.encode({"i": i}))
            _until(lambda: loop.dropped == 5)
            svc.release.set()
            replies = [next(iter(r)) for r in [first, *queued]]
            assert [codec.decode_raw(r.ok.payload.to_bytes())["n"] for r in replies] == [1, 2, 3]
            _until(lambda: len(svc.notes) == 3)
            assert svc.notes == [5, 6, 7]
            assert call(session, HOLD_KEY, {"n": 9}, timeout=10)["n"] == 9  # serving as before
            pub.undeclare()
        finally:
            svc.release.set()
            stop.set()
            worker.join(timeout=5)
            loop.undeclare()


class Streamed(Service):
    """A service fed a stream of messages, each taking a little work, and asked a quick query."""

    name = "streamed"

    def __init__(self, cfg, port, instance="0"):
        super().__init__(cfg, port, instance)
        self.notes = 0

    @classmethod
    def queryables(cls, instance):
        return {HOLD_KEY: (codec.Schema(), "ping")}

    @classmethod
    def subscribes(cls, instance):
        return {NOTE_KEY: "note"}

    def ping(self, req):
        return {"notes": self.notes}

    def note(self, msg):
        time.sleep(0.002)
        self.notes += 1


def test_a_message_stream_does_not_starve_queries(cfg, session):
    """Messages arrive faster than they are served (a lockstep sim's state, a reacher's commands):
    a query sent meanwhile is answered while the stream still runs, not after it."""
    from reach.services.common.zenoh_io import open_session
    cfg = config.override(cfg, ["zenoh.sub_queue_max=100000"])
    stop, flood_on = threading.Event(), threading.Event()
    with open_session(cfg, connect_timeout_ms=10000) as svc_session:
        svc = Streamed(cfg, ZenohPort(svc_session))
        loop = _Loop(svc, svc_session, stop, cfg.zenoh)
        loop.declare()
        worker = threading.Thread(target=loop.worker, daemon=True)
        worker.start()
        pub = session.declare_publisher(NOTE_KEY)

        def flood():
            flood_on.set()
            for i in range(4000):  # 4000 x 2 ms of work: about 8 s of backlog
                pub.put(codec.encode({"i": i}))
        try:
            wait_alive(session, [("streamed", "0")], timeout=20)
            th = threading.Thread(target=flood, daemon=True)
            th.start()
            flood_on.wait(5)
            _until(lambda: len(loop.subs) > 200)  # the backlog is there
            out = call(session, HOLD_KEY, {}, timeout=5)
            assert out["notes"] < 3000 and len(loop.subs) > 0  # answered with the stream still queued
            th.join(timeout=30)
        finally:
            pub.undeclare()
            stop.set()
            worker.join(timeout=5)
            loop.undeclare()


def test_a_flood_of_large_requests_gets_busy_and_does_not_grow_a_sims_memory(procs, session):
    """400 fk requests of 0.5 MB each at once on a sim bounded at 2 waiting (tests/flood.py): most
    are answered busy at once, the sim's peak memory grows by less than half the flood's 200 MB,
    and it answers a valid request correctly afterwards. (Measured: +75 MB for 200 or 400
    requests, what Zenoh buffers in flight; unbounded, 200 requests took +132 MB and 400 would
    take more.)"""
    p = procs.start("sim-0", "reach.services.sim", "--id", "0", sets=["zenoh.queue_max=2"])
    wait_alive(session, [("sim", "0")], timeout=60)
    f = FL.flood(session, p.pid, sim=0, n=400)
    print(f"\nflood: {f.ok} answered, {f.busy} busy, sim peak RSS +{f.grown_mb:.1f} MB")
    assert f.other == [] and f.ok >= 1 and f.busy >= 1 and f.ok + f.busy == 400
    assert f.grown_mb < 100, f.grown_mb
    assert f.after_ok


@pytest.fixture
def planner(procs, session, tiny_models):
    shutil.copytree(tiny_models, procs.tmp / "home" / "models")
    procs.start("planner", "reach.services.planner")
    wait_alive(session, [("planner", "0")], timeout=90)
    return procs


def plan_requests(cfg, n: int) -> list[dict]:
    starts = babble.start_poses(cfg, 8)
    targets = task.arc_points(cfg, np.linspace(20, 160, n))
    return [{"goal": {"target": targets[k].tolist()}, "start": {"joints": starts[k % 8].tolist()},
             "params": {"mode": "faithful" if k % 5 == 4 else "default"}} for k in range(n)]


def outcome(handler) -> tuple:
    """What a plan reply says, timings left out: the path and commands, or the error."""
    r = next(iter(handler))
    if r.ok is None:
        e = codec.decode_raw(r.err.payload.to_bytes())["error"]
        return "error", e["code"], e["message"], e["field"]
    m = codec.decode_raw(r.ok.payload.to_bytes())
    return m["reached"], m["reason"], m["neurons"].tolist(), m["commands"].tobytes(), m["mode"]


def test_the_planner_answers_concurrent_requests_as_it_answers_them_one_by_one(planner, session, cfg):
    reqs = plan_requests(cfg, 24)
    ask = lambda r: session.get(keys.PLANNER_PLAN, payload=codec.encode(r), timeout=60)  # noqa: E731
    serial = [outcome(ask(r)) for r in reqs]
    assert sum(o[0] != "error" and len(o[2]) > 1 for o in serial) >= 3  # plans that moved (a tiny model)
    for _ in range(2):  # all at once: the planner's workers take them side by side
        pending = [ask(r) for r in reqs]
        assert [outcome(h) for h in pending] == serial
    assert "on 4 worker(s)" in planner.log("planner")
