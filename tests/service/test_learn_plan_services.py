"""Learner and planner as real processes: train over Zenoh, announce, pick up, plan, execute,
online updates, every bad request answered with a code; and the README's outside client."""

import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import REPO
from reach.services.common import store
from reach.services.common.zenoh_io import call, wait_alive
from reach.shared.wire import codec, keys
from reach.shared.babbling import babble, task

TINY = ["ae.max_updates=400", "bundle.online_batch=10"]


@pytest.mark.slow
def test_learn_announce_plan_execute_and_errors(procs, session, cfg):
    sets = TINY
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    procs.start("babbler", "reach.services.babbler")
    procs.start("learner", "reach.services.learner", sets=sets)
    procs.start("planner", "reach.services.planner", sets=sets)
    wait_alive(session, [("sim", "0"), ("babbler", "0"), ("learner", "0"), ("planner", "0")], timeout=90)
    target = task.arc_point(cfg, 10.0)

    # before any model: a clear error, the planner keeps serving
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.PLANNER_PLAN, {"goal": {"target": target}}, timeout=30)
    assert e.value.code == "no_model"
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.LEARNER_TRAIN, {}, timeout=30)
    assert e.value.code == "no_dataset"

    call(session, keys.BABBLER_RUN, {"episodes": 120, "starts": 8, "seed": 2}, timeout=300)
    announced = []
    sub = session.declare_subscriber(keys.LEARNER_ANNOUNCE, lambda s: announced.append(codec.decode_raw(s.payload.to_bytes())))
    out = call(session, keys.LEARNER_TRAIN, {"latent_dim": 5, "phi": 3}, timeout=600)
    m = out["metrics"]
    assert m["n_neurons"] > m["n_connected"] > 0 and m["n_synapses"] > 0 and 0 < m["test_rmse"] < 0.3
    man = call(session, keys.LEARNER_MODEL, {}, timeout=30)["manifest"]
    assert man["version"] == out["version"] and man["config"]["ae"]["latent_dim"] == 5
    time.sleep(1.0)
    assert [a["version"] for a in announced] == [out["version"]]
    assert call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"] == out["version"]

    # a plan with the default start (the sim's current state), executed in the sim
    call(session, keys.sim(0, "reset"), {"q": store.load_model(procs.tmp / "home").decoded[0, :5].astype(float)}, timeout=30)
    q0 = babble.start_poses(cfg, 8)[3]
    p = call(session, keys.PLANNER_PLAN, {"goal": {"target": target.tolist()}, "start": {"joints": q0.tolist()},
                                          "execute": True}, timeout=60)
    assert p["model"] == out["version"] and p["commands"].shape[1] == 10 and p["predicted_hand"].shape[1] == 3
    assert p["neurons"].dtype == np.int64 and len(p["neurons"]) >= 1
    assert p["reached"] and p["distance_m"] < 0.05
    t = p["timing_ms"]  # the service's share of the round trip: the plan's stages, the queue, the request's decode
    assert {"goal", "plan", "decode", "total", "queued", "request_decode"} <= set(t) and min(t.values()) >= 0.0
    # the same plan with corrective submovements, scored on the hand the sim reports
    pc = call(session, keys.PLANNER_PLAN, {"goal": {"target": target.tolist()}, "start": {"joints": q0.tolist()},
                                           "execute": True, "corrections": 3}, timeout=60)
    assert pc["main_distance_m"] == pytest.approx(p["distance_m"], abs=1e-9) and 0 <= pc["submovements"] <= 4
    # no worse than the move alone: a submovement that made it worse is undone (back to within 0.1 mm)
    assert pc["distance_m"] <= pc["main_distance_m"] + 1e-4
    assert pc["distance_m"] == pytest.approx(float(np.linalg.norm(pc["final_hand"] - target)), abs=1e-9)
    # obstacles travel in the request: a box on the executed hand path; the sim executes with it
    # at the path's point farthest from both its ends, so that the grown box covers neither the
    # start (a start image all inside it is refused) nor the target
    eh = np.asarray(p["executed_hand"])
    mid = eh[int(np.argmax(np.minimum(np.linalg.norm(eh - eh[0], axis=1), np.linalg.norm(eh - target, axis=1))))]
    box = [{"box": {"centre": mid.tolist(), "half_size": [0.02, 0.02, 0.02]}}]
    po = call(session, keys.PLANNER_PLAN, {"goal": {"target": target.tolist()}, "start": {"joints": q0.tolist()},
                                           "execute": True, "obstacles": box, "margin": 0.01,
                                           "params": {"hand_clearance": 0.03}}, timeout=60)
    assert po["n_inhibited"] > 0 and isinstance(po["contacts"], int) and isinstance(po["contact_links"], list)
    assert po["clearance_m"] == 0.03
    # a clearance ladder on the wire (a list): the reply names the clearance of the plan it returns
    pl = call(session, keys.PLANNER_PLAN, {"goal": {"target": target.tolist()}, "start": {"joints": q0.tolist()},
                                           "obstacles": box, "params": {"hand_clearance": 0.01,
                                                                        "clearance_ladder": [0.05, 0.03]}}, timeout=60)
    assert pl["clearance_m"] in (0.05, 0.03, 0.01) and (pl["reached"] or pl["clearance_m"] == 0.01)
    # weighted mode through the service (plan.mode is a request parameter)
    pw = call(session, keys.PLANNER_PLAN, {"goal": {"target": target.tolist()}, "start": {"joints": q0.tolist()},
                                           "params": {"mode": "weighted", "facility": 2.0}, "execute": True}, timeout=60)
    assert pw["mode"] == "weighted" and pw["reached"] and pw["distance_m"] < 0.05
    # from starts between the babbled ones with a one-neuron start image: a plan that finds no path
    # without the entry reaches with it, and says how far it moved to enter the map
    narrow = {"start_group": 1, "start_fallback": 1}
    entered = []
    for q in babble.general_starts(cfg, 8):
        for deg in (-30.0, 0.0, 30.0):
            req = {"goal": {"target": task.arc_point(cfg, deg).tolist()}, "start": {"joints": q.tolist()}}
            none = call(session, keys.PLANNER_PLAN, {**req, "params": {**narrow, "entry": "none"}}, timeout=60)
            if none["reason"] == "no_path":
                pe = call(session, keys.PLANNER_PLAN, {**req, "params": narrow}, timeout=60)
                assert pe["reached"] and 0 < pe["entry_rad"] <= 1.0 and "entry_rad" not in none
                entered.append(pe["entry_rad"])
    assert entered, "no start without a way out: the entry was never needed"
    blind = call(session, keys.sim(0, "execute"), {"cmd": p["commands"], "start": p["commands"][0, :5],
                                                   "obstacles": box}, timeout=60)
    assert blind["contacts"] > 0  # the box is on the free plan's path
    print(f"\nobstacle plan: reached={po['reached']}, {po['contacts']} contact steps, "
          f"{po.get('distance_m', float('nan')) * 100:.2f} cm; the free plan in the box's scene: {blind['contacts']}")
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.PLANNER_PLAN, {"goal": {"target": target.tolist()}, "start": {"joints": q0.tolist()},
                                          "obstacles": [{"sphere": {"centre": target.tolist(), "radius": 0.02}}]},
             timeout=30)
    assert e.value.code == "bad_request" and e.value.field == "obstacles", e.value
    pf = call(session, keys.PLANNER_PLAN, {"goal": {"target": target}, "start": {"joints": q0},
                                           "params": {"mode": "faithful"}}, timeout=60)
    assert pf["mode"] == "faithful"
    d = call(session, keys.PLANNER_PLAN, {"goal": {"target": target}}, timeout=60)  # start from the sim's state
    assert d["commands"].shape[1] == 10

    bad = [({"goal": {"target": [0.4, 0.2]}}, "bad_request", "shape"),
           ({"goal": {"target": [0.4, float("nan"), 0.1]}}, "bad_request", "NaN"),
           ({"goal": {"target": [1, 2, 3]}, "speed": 1}, "bad_request", "unknown field"),
           ({"goal": {}}, "bad_request", "exactly one"),
           ({"goal": {"target": [1, 2, 3]}, "params": {"mode": "magic"}}, "bad_request", "unknown value"),
           ({"goal": {"target": [2.0, 2.0, 2.0]}, "start": {"joints": q0}}, "unreachable", "cm from the nearest"),
           ({"goal": {"state": [0.0] * 22}}, "bad_request", "shape")]
    for req, code, words in bad:
        with pytest.raises(codec.RemoteError) as e:
            call(session, keys.PLANNER_PLAN, req, timeout=30)
        assert e.value.code == code and words in e.value.message, (req, e.value)
    assert call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"] == out["version"]  # still serving
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.LEARNER_TRAIN, {"variant": "wide"}, timeout=30)
    assert e.value.code == "bad_request"

    # online bundle updates: new babbling episodes update B, a new version is announced and used
    call(session, keys.BABBLER_RUN, {"episodes": 20, "starts": 8, "seed": 9}, timeout=300)
    deadline = time.monotonic() + 60
    while len(announced) < 3 and time.monotonic() < deadline:
        time.sleep(0.2)
    sub.undeclare()
    assert len(announced) >= 3 and all(a["online"] for a in announced[1:])
    new = store.load_model(procs.tmp / "home", announced[-1]["version"])
    old = store.load_model(procs.tmp / "home", out["version"])
    assert new.n_neurons == old.n_neurons and new.n_synapses > old.n_synapses
    time.sleep(0.5)
    assert call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"] == announced[-1]["version"]

    # the README's client, as a separate process with only zenoh and msgpack
    ex = [sys.executable, str(REPO / "examples" / "plan_client.py"), "--router", cfg.zenoh.router]
    ok = subprocess.run(ex + [str(x) for x in target], capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0 and "reached=" in ok.stdout, ok.stdout + ok.stderr
    far = subprocess.run(ex + ["2", "2", "2"], capture_output=True, text=True, timeout=60)
    assert "error unreachable" in far.stdout, far.stdout + far.stderr
    bad = subprocess.run(ex + ["--request", '{"goal": {"target": [0.4, 0.2]}}'], capture_output=True, text=True, timeout=60)
    assert "error bad_request" in bad.stdout and "goal.target" in bad.stdout, bad.stdout + bad.stderr
    # with obstacles: a box far from arm and target is planned around (and reported), one on the target refused
    box = subprocess.run(ex + [str(x) for x in target] + ["--box", "0.0", "-0.6", "-0.6", "0.02", "0.02", "0.02"],
                         capture_output=True, text=True, timeout=60)
    assert box.returncode == 0 and "reached=" in box.stdout and "neurons inhibited" in box.stdout, box.stdout + box.stderr
    on = subprocess.run(ex + [str(x) for x in target] + ["--sphere"] + [str(x) for x in target] + ["0.03"],
                        capture_output=True, text=True, timeout=60)
    assert "error bad_request" in on.stdout and "obstacles" in on.stdout, on.stdout + on.stderr
