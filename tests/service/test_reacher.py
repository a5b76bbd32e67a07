"""The closed loop over Zenoh: real router, sims and reacher processes on loopback.

A module fixture babbles a small eight-start dataset and learns a model in this process (as
tests/unit/test_properties_learned.py does), stores it in a home the services read, and starts a
router, sim 0 on the lockstep clock (deterministic, fast), sim 1 on the real-time clock, and the
reacher. The tests then talk only Zenoh: goals on reach/reacher/goal, status from
reach/reacher/status, pushes on reach/sim/0/push, the hand from the sim's state.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from conftest import Procs, free_port
from reach.services.babbler.run import RunParams, run_local
from reach.services.common import store
from reach.services.common.pipeline import learn_and_store
from reach.services.common.zenoh_io import call, open_session, wait_alive
from reach.shared import config
from reach.shared.babbling import babble
from reach.shared.planning.reach_planner import ReachPlanner
from reach.shared.wire import codec, keys
from reach_pairs import draw_pairs

OVERRIDES = ["ae.max_updates=600"]
ENDS = ("arrived", "stopped", "failed")
# The control step of the main move at which the tests act from outside (change the goal, remove
# it, push): early in the move, since a main move of the small map can be as short as 6 moves
# (it was on 2026-12-20, when the numpy/scipy builds changed the map; the tests waited for step 8).
MID_STEP = 3


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("reacher")
    cfg = config.load(overrides=OVERRIDES)
    home = tmp / "home"
    s = run_local(cfg, home, RunParams("train", 240, 8, 11))
    learn_and_store(cfg, home, s.dataset)
    procs = Procs(tmp, free_port())
    procs.start("router", "reach.services.router")
    procs.start("sim-0", "reach.services.sim", "--id", "0", sets=["stream.clock=lockstep"])
    procs.start("sim-1", "reach.services.sim", "--id", "1")
    env = procs.env
    procs.env = {**env, "RERUN": "on", "REACH_RERUN_DIR": str(tmp / "rrd")}  # the reacher records its view
    procs.env.pop("REACH_RERUN_PROXY", None)
    procs.start("reacher", "reach.services.reacher", sets=OVERRIDES)
    procs.env = env
    ccfg = config.load(None, procs.sets + OVERRIDES)
    try:
        with open_session(ccfg, connect_timeout_ms=10000) as session:
            wait_alive(session, [("sim", "0"), ("sim", "1"), ("reacher", "0")], timeout=90)
            rp = ReachPlanner(store.load_model(home), cfg.task.dt)
            yield dict(cfg=cfg, session=session, procs=procs, pairs=draw_pairs(cfg, rp, 6, seed=123),
                       qs=babble.start_poses(cfg, 8), rrd=tmp / "rrd", model=rp.model, cfg_router=ccfg.zenoh.router)
    finally:
        procs.stop_all()


class Statuses:
    def __init__(self, session) -> None:
        self.items: list[dict] = []
        self.sub = session.declare_subscriber(keys.REACHER_STATUS,
                                              lambda s: self.items.append(codec.decode_raw(s.payload.to_bytes())))

    def wait(self, pred, timeout: float = 60.0) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for st in list(self.items):
                if pred(st):
                    return st
            time.sleep(0.005)
        raise AssertionError(f"no such status within {timeout} s; last: {self.items[-1:] or None}")

    def end(self, reach: int) -> dict:
        return self.wait(lambda s: s["reach"] == reach and s["phase"] in ENDS)

    def close(self) -> None:
        self.sub.undeclare()


def _start(st, s0: int, target, sim: int = 0) -> int:
    call(st["session"], keys.sim(sim, "reset"), {"q": st["qs"][s0]})
    return call(st["session"], keys.REACHER_GOAL, {"target": np.asarray(target), "sim": sim})["reach"]


def _hand(st, sim: int = 0) -> np.ndarray:
    return call(st["session"], keys.sim(sim, "state"))["hand"]


def test_a_live_reach_arrives_with_corrective_submovements(stack):
    """Phases moving -> settling -> correcting -> arrived; the status's distance is what the sim
    shows; submovements bring the hand nearer than the main move left it."""
    sts = Statuses(stack["session"])
    try:
        main, final = [], []
        for s0, g1, _, _ in stack["pairs"][:4]:
            n = _start(stack, s0, g1)
            end = sts.end(n)
            mine = [x for x in sts.items if x["reach"] == n]
            phases = [x["phase"] for x in mine]
            assert phases[0] == "moving" and end["phase"] == "arrived", (phases[-3:], end)
            settled = [x for x in mine if x["phase"] == "settling"][-1]
            d = np.linalg.norm(_hand(stack) - g1)
            assert abs(end["distance_m"] - d) < 1e-9
            main.append(settled["distance_m"])
            final.append(d)
            assert end["submovements"] <= stack["cfg"].correct.budget + 1
        print(f"\nlive: main move median {100 * np.median(main):.2f} cm -> {100 * np.median(final):.3f} cm")
        assert np.median(final) < min(0.005, np.median(main) / 3)
    finally:
        sts.close()


def test_goal_changed_over_zenoh_mid_way_is_sought(stack):
    sts = Statuses(stack["session"])
    try:
        for s0, g1, g2, _ in stack["pairs"][:3]:
            n = _start(stack, s0, g1)
            sts.wait(lambda s: s["reach"] == n and s["phase"] == "moving" and s["step"] >= MID_STEP)
            assert call(stack["session"], keys.REACHER_GOAL, {"target": g2})["reach"] == n
            end = sts.end(n)
            hand = _hand(stack)
            assert end["phase"] == "arrived"
            np.testing.assert_allclose(end["target"], g2)
            assert np.linalg.norm(hand - g2) < 0.02 and np.linalg.norm(hand - g1) > 3 * np.linalg.norm(hand - g2)
    finally:
        sts.close()


def test_goal_removed_over_zenoh_stops_the_arm_within_two_moves(stack):
    sts = Statuses(stack["session"])
    try:
        for s0, g1, _, _ in stack["pairs"][:3]:
            n = _start(stack, s0, g1)
            sts.wait(lambda s: s["reach"] == n and s["phase"] == "moving" and s["step"] >= MID_STEP)
            call(stack["session"], keys.REACHER_GOAL, {"stop": True})
            end = sts.end(n)
            assert end["phase"] == "stopped"
            mine = [x for x in sts.items if x["reach"] == n]
            at = next((x for x in mine if x.get("event") == "stop"), None)  # where the loop took the stop
            if at is None:  # the main move was over when the stop came (a loaded machine): it ends
                # the submovement in progress, the arm brought to rest where it is
                assert end.get("reason") == "goal removed while correcting", end
            else:
                last = [x for x in mine if x["phase"] in ("moving", "stopping")][-1]
                assert last["moves"] - at["moves"] <= 2, (at, last)  # release_steps - 1 more moves at most
            h = _hand(stack)
            time.sleep(0.3)
            assert np.linalg.norm(_hand(stack) - h) < 1e-3  # lockstep: nothing moves without commands
    finally:
        sts.close()


def test_a_push_from_outside_is_absorbed(stack):
    sts = Statuses(stack["session"])
    try:
        d = []
        for s0, g1, _, _ in stack["pairs"][:3]:
            n = _start(stack, s0, g1)
            sts.wait(lambda s: s["reach"] == n and s["phase"] == "moving" and s["step"] >= MID_STEP)
            before = call(stack["session"], keys.sim(0, "state"))["q"]
            assert call(stack["session"], keys.sim(0, "push"), {"dq": [2.0, -1.5, 0.0, 1.0, 0.0]})["pushes"] >= 1
            end = sts.end(n)
            assert end["phase"] == "arrived"
            d.append(np.linalg.norm(_hand(stack) - g1))
            assert before.shape == (5,)
        assert max(d) < 0.02
    finally:
        sts.close()


def test_a_force_on_the_hand_from_outside_is_absorbed(stack):
    """push {force, duration_s}: 30 N down on the hand for half a second mid-reach, on the
    real-time sim (on the lockstep one half a second of force would be over in a few ms of the
    client's time, and it acts per control step either way); the reach still arrives."""
    sts = Statuses(stack["session"])
    try:
        s0, g1, _, _ = stack["pairs"][3]
        call(stack["session"], keys.sim(1, "reset"), {"q": stack["qs"][s0]})
        n = call(stack["session"], keys.REACHER_GOAL, {"target": np.asarray(g1), "sim": 1})["reach"]
        sts.wait(lambda s: s["reach"] == n and s["phase"] == "moving" and s["step"] >= MID_STEP)
        out = call(stack["session"], keys.sim(1, "push"), {"force": [0.0, 0.0, -30.0], "duration_s": 0.5})
        assert out["pushes"] >= 1
        end = sts.end(n)
        assert end["phase"] == "arrived", end
        assert np.linalg.norm(_hand(stack, 1) - g1) < 0.02
        for bad, field in (({"force": [0.0, 0.0, -1e4], "duration_s": 0.5}, "force"),
                           ({"force": [0.0, 0.0, -1.0]}, "duration_s"),
                           ({"force": [0.0, 0.0, -1.0], "duration_s": 0.5, "dq": [0.0] * 5}, "dq")):
            with pytest.raises(codec.RemoteError) as e:
                call(stack["session"], keys.sim(1, "push"), bad)
            assert e.value.field == field, (bad, e.value)
    finally:
        sts.close()


def test_watchdog_on_the_realtime_clock_holds_a_silent_client(stack):
    """A client streams 10 commands to sim 1 (real time) and goes silent: the sim holds the arm
    still (state ``holding``), the hand moves < 1 mm over the next second."""
    s = stack["session"]
    q0 = stack["qs"][2]
    call(s, keys.sim(1, "reset"), {"q": q0})
    states: list[dict] = []
    sub = s.declare_subscriber(keys.sim(1, "state"), lambda m: states.append(codec.decode_raw(m.payload.to_bytes())))
    try:
        pub = s.declare_publisher(keys.sim(1, "command"))
        q = q0.copy()
        for k in range(10):
            q = q + np.r_[0.4 * 0.05, 0, 0, 0, 0]
            pub.put(codec.encode({"q": q, "qd": [0.4, 0, 0, 0, 0], "seq": 1000 + k}))
            time.sleep(0.05)
        time.sleep(0.6)
        assert any(x["cmd_seq"] >= 1000 and not x["holding"] for x in states)
        assert states[-1]["holding"]
        h = states[-1]["hand"]
        time.sleep(1.0)
        assert np.linalg.norm(states[-1]["hand"] - h) < 1e-3
        # a command outside the limits is refused, reported, and the arm keeps holding
        pub.put(codec.encode({"q": q + np.r_[0, 2.0, 0, 0, 0], "qd": np.zeros(5), "seq": 2000}))
        time.sleep(0.3)
        assert "limit" in (states[-1]["rejected"] or "") and states[-1]["holding"] and states[-1]["cmd_seq"] < 2000
        pub.undeclare()
    finally:
        sub.undeclare()


def test_goal_errors_name_the_problem(stack):
    s = stack["session"]
    for msg, code, field in (({"target": [2.0, 2.0, 2.0]}, "unreachable", "target"),
                             ({}, "bad_request", "target"),
                             ({"target": [0.3, 0.1, 0.0], "stop": True}, "bad_request", "target"),
                             ({"target": [0.3, 0.1, 0.0], "sim": 7}, None, None),
                             ({"target": [0.3, "x", 0.0]}, "bad_request", "target")):
        with pytest.raises(codec.RemoteError) as e:
            call(s, keys.REACHER_GOAL, msg, timeout=10)
        if code is not None:
            assert e.value.code == code and e.value.field == field, (msg, e.value)
        else:  # an arc target on a sim nobody runs: no_sim (or unreachable, if the small map misses it)
            assert e.value.code in ("no_sim", "unreachable"), e.value
    assert call(s, keys.REACHER_GOAL, {"stop": True})["accepted"] is False  # nothing to stop


def test_the_readme_live_client_reaches_changes_goal_and_reports(stack):
    """examples/live_client.py, a separate process with only zenoh and msgpack."""
    import subprocess
    import sys

    from conftest import REPO
    s0, g1, g2, _ = stack["pairs"][1]
    call(stack["session"], keys.sim(0, "reset"), {"q": stack["qs"][s0]})
    ex = [sys.executable, str(REPO / "examples" / "live_client.py"), "--router", stack["cfg_router"]]
    out = subprocess.run(ex + [str(x) for x in g1] + ["--then", *map(str, g2)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and "new goal" in out.stdout and "arrived:" in out.stdout, out.stdout + out.stderr
    d = float(out.stdout.split("arrived:")[1].split("cm")[0])
    assert abs(d / 100 - np.linalg.norm(_hand(stack) - g2)) < 1e-4  # what it printed is what the sim shows
    far = subprocess.run(ex + ["2", "2", "2"], capture_output=True, text=True, timeout=60)
    assert "error unreachable" in (far.stdout + far.stderr), far.stdout + far.stderr


def test_the_cli_reaches_pushes_and_stops(stack):
    """`reach reach --target`, `reach push`, `reach reach --no-wait` and `reach reach --stop`, as a
    user types them (their own processes, the stack's router)."""
    import subprocess
    import sys

    from conftest import REPO

    def cli(*args):
        cmd = [sys.executable, "-m", "reach.services.cli", "--set", f"zenoh.router={stack['cfg_router']}", *args]
        return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)
    s0, g1, g2, _ = stack["pairs"][2]
    call(stack["session"], keys.sim(0, "reset"), {"q": stack["qs"][s0]})
    r = cli("reach", "--target", *map(str, g1))
    assert r.returncode == 0 and "moving" in r.stdout and ": arrived" in r.stdout, r.stdout + r.stderr
    d = float(r.stdout.split(": arrived")[1].split(",")[1].split("cm")[0])
    assert abs(d / 100 - np.linalg.norm(_hand(stack) - g1)) < 1e-4
    r = cli("push", "--dq", "1", "0", "0", "0", "0")
    assert r.returncode == 0 and "pushed" in r.stdout, r.stdout + r.stderr
    sts = Statuses(stack["session"])
    try:
        # on sim 1, the real-time clock: the reach lasts seconds, not the lockstep sim's few ms
        call(stack["session"], keys.sim(1, "reset"), {"q": stack["qs"][s0]})
        # the stop's own process, started (imports done) before the reach it stops: a real-time
        # reach lasts seconds, a CLI's start on a loaded machine can too
        stop = subprocess.Popen(
            [sys.executable, "-c", "import sys, zenoh, reach.client; from reach.services.cli import main; "
                                   "print('ready', flush=True); sys.stdin.readline(); raise SystemExit(main(sys.argv[1:]))",
             "--set", f"zenoh.router={stack['cfg_router']}", "reach", "--stop"],
            cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert stop.stdout.readline().strip() == "ready"
            r = cli("reach", "--target", *map(str, g2), "--sim", "1", "--no-wait")
            assert r.returncode == 0 and "goal set" in r.stdout, r.stdout + r.stderr
            n = int(r.stdout.split("reach ")[1].split(":")[0])
            sts.wait(lambda x: x["reach"] == n and x["step"] >= 3)
            out, err = stop.communicate("\n", timeout=60)
        finally:
            if stop.poll() is None:
                stop.kill()
        assert stop.returncode == 0 and "goal removed" in out, out + err
        assert sts.end(n)["phase"] == "stopped"
    finally:
        sts.close()
    r = cli("push", "--dq", "99", "0", "0", "0", "0")  # above stream.max_push: refused, named
    assert r.returncode == 1 and "max_push" in r.stderr, r.stdout + r.stderr


def test_the_rerun_view_shows_hand_target_neuron_and_front(stack):
    """Last in the module: the reacher, stopped with SIGTERM, flushes its recording; the view has
    the hand, its trail, the target, the current neuron, the distance and one spreading front per
    goal, each front at most viz.PLAN_POINTS neurons of the map."""
    import signal

    from reach.services.common import viz
    from test_rerun import read_rrd
    sts = Statuses(stack["session"])
    try:
        s0, g1, g2, _ = stack["pairs"][0]
        n = _start(stack, s0, g1)
        sts.wait(lambda x: x["reach"] == n and x["step"] >= 3)
        call(stack["session"], keys.REACHER_GOAL, {"target": np.asarray(g2)})
        sts.end(n)
    finally:
        sts.close()
    stack["procs"].kill("reacher", signal.SIGTERM)
    rrds = list(stack["rrd"].glob("reacher-*.rrd"))
    assert len(rrds) == 1, rrds
    ents = read_rrd(rrds[0])
    for e in ("/world/live/hand", "/world/live/hand/trail", "/world/live/target", "/world/live/neuron",
              "/world/live/front", "/live/distance_m", "/live/phase"):
        assert e in ents, (e, sorted(ents))
        assert {"live_step", "reach"} <= ents[e]["timelines"], (e, ents[e]["timelines"])
    front = ents["/world/live/front"]
    assert front["rows"] >= 2  # every reach's first goal and the changed one, at least
    assert all(0 < k <= min(viz.PLAN_POINTS, len(stack["model"].connected)) for k in front["instances"])
    assert "Points3D:colors" in front["columns"]
    assert ents["/world/live/hand"]["rows"] > 10
