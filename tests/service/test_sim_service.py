"""The sim service as a real process on loopback Zenoh: every query, bad input per query."""

import threading
import time

import numpy as np
import pytest

from reach.services.common.zenoh_io import alive, call, wait_alive
from reach.shared.wire import codec, keys

Q0 = np.array([0.3, -0.3, 0.2, 0.8, 0.3])
Q1 = np.array([0.9, -0.6, -0.2, 1.4, 0.6])


def reach_cmd(dt=0.05, T=2.0):
    n = int(round(T / dt)) + 1
    tau = np.linspace(0, 1, n)[:, None]
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
    return np.hstack([Q0 + (Q1 - Q0) * s, (Q1 - Q0) * ds])


@pytest.fixture
def sims(procs, session):
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    procs.start("sim-1", "reach.services.sim", "--id", "1")
    wait_alive(session, [("sim", "0"), ("sim", "1")], timeout=60)
    return procs


def test_fk_execute_reset_state(sims, session):
    fk = call(session, keys.sim(0, "fk"), {"q": Q1})
    assert fk["hand"].shape == (1, 3)
    batch = call(session, keys.sim(1, "fk"), {"q": np.vstack([Q0, Q1])})
    np.testing.assert_allclose(batch["hand"][1], fk["hand"][0], atol=1e-9)

    stream = []
    sub = session.declare_subscriber(keys.sim(0, "stream"), lambda s: stream.append(s.payload.to_bytes()))
    cmd = reach_cmd()
    ex = call(session, keys.sim(0, "execute"), {"cmd": cmd, "start": Q0})
    time.sleep(0.3)
    sub.undeclare()
    assert ex["samples"].shape == (len(cmd), 23) and ex["hand"].shape == (len(cmd), 3)
    np.testing.assert_allclose(ex["samples"][:, :10], cmd)  # motor part = the command
    assert np.linalg.norm(ex["final_hand"] - fk["hand"][0]) < 0.005
    assert len(stream) > 0 and codec.decode_raw(stream[0])["a"].shape == (23,)

    st = call(session, keys.sim(0, "state"))
    np.testing.assert_allclose(st["q"], ex["final_q"], atol=1e-6)
    r = call(session, keys.sim(0, "reset"), {"q": Q0.tolist()})  # plain lists work too
    np.testing.assert_allclose(r["q"], Q0, atol=1e-9)


def test_execute_with_obstacles_reports_contacts(sims, session):
    """An outside client places a box on the reach's path in the request: that execution runs in a
    scene with it and reports the contacts; the next one, without obstacles, is the arm alone."""
    cmd = reach_cmd()
    mid = call(session, keys.sim(0, "fk"), {"q": cmd[len(cmd) // 2, :5]})["hand"][0]
    box = {"box": {"centre": mid.tolist(), "half_size": [0.04, 0.04, 0.04]}}
    free = call(session, keys.sim(0, "execute"), {"cmd": cmd, "start": Q0})
    hit = call(session, keys.sim(0, "execute"), {"cmd": cmd, "start": Q0, "obstacles": [box], "margin": 0.01})
    assert "contacts" not in free
    assert hit["contacts"] > 10 and hit["contact_links"] and 0.0 < hit["first_contact_s"] < 2.0
    assert hit["max_penetration_m"] > 0.0
    again = call(session, keys.sim(0, "execute"), {"cmd": cmd, "start": Q0})
    np.testing.assert_array_equal(again["samples"], free["samples"])
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.sim(0, "execute"), {"cmd": cmd, "obstacles": [{"sphere": {"centre": [0, 0, 0]}}]})
    assert e.value.code == "bad_request" and e.value.field == "obstacles[0].sphere.radius", e.value


@pytest.mark.parametrize("key, msg, words", [
    ("execute", {"cmd": np.zeros((10, 9))}, "wrong shape"),
    ("execute", {"cmd": np.full((10, 10), np.nan)}, "NaN"),
    ("execute", {"cmd": np.tile(np.r_[[4.0, 0, 0, 0, 0], np.zeros(5)], (10, 1))}, "limit"),
    ("execute", {"cmd": reach_cmd(), "speed": 2}, "unknown field"),
    ("execute", {}, "missing"),
    ("execute", {"cmd": reach_cmd(), "start": [0, 0, 0]}, "wrong shape"),
    ("fk", {"q": [1, 2]}, "shape"),
    ("fk", {"q": [0, 0, 0, 0, float("nan")]}, "NaN"),
    ("reset", {"q": [9, 0, 0, 0, 0]}, "limit"),
    ("state", {"x": 1}, "unknown field"),
])
def test_bad_input_gets_an_error_and_the_sim_keeps_serving(sims, session, key, msg, words):
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.sim(0, key), msg)
    assert e.value.code == "bad_request" and words in e.value.message, e.value.message
    assert call(session, keys.sim(0, "fk"), {"q": Q0})["hand"].shape == (1, 3)


def test_sims_run_side_by_side_and_liveliness_tracks_them(sims, session):
    results = {}

    def run(i):
        results[i] = call(session, keys.sim(i, "execute"), {"cmd": reach_cmd(), "start": Q0})

    ts = [threading.Thread(target=run, args=(i,)) for i in (0, 1)]
    [t.start() for t in ts]
    [t.join() for t in ts]
    np.testing.assert_allclose(results[0]["samples"], results[1]["samples"])  # deterministic
    assert {("sim", "0"), ("sim", "1")} <= set(alive(session))
    sims.kill("sim-1")
    time.sleep(0.5)
    assert ("sim", "1") not in alive(session)
