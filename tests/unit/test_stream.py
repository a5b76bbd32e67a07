"""Streamed control of a real Sim (shared/body/stream.py): latest command wins, a refused command
is reported and changes nothing, the watchdog holds a silent client's arm, a push moves it."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared import config
from reach.shared.body.sim import CommandError, Sim
from reach.shared.body.stream import SimStream

Q0 = np.array([0.3, -0.3, 0.2, 0.8, 0.3])


@pytest.fixture
def stream():
    cfg = config.load(None, [])
    sim = Sim(cfg)
    sim.reset(Q0)
    return SimStream(sim, cfg.stream)


def _ramp(stream: SimStream, steps: int, speed: float = 0.5) -> np.ndarray:
    """Joint 0 at ``speed`` rad/s for ``steps`` control steps; the last command's position."""
    q = Q0.copy()
    for k in range(steps):
        q = q + np.r_[speed * stream.sim.dt, 0, 0, 0, 0]
        stream.command(np.r_[q, speed, 0, 0, 0, 0], seq=k)
        st = stream.step()
        assert st["cmd_seq"] == k and not st["holding"] and st["rejected"] is None
    return q


def test_the_arm_follows_streamed_commands(stream):
    q = _ramp(stream, 20)
    st = stream.step()
    assert abs(st["q"][0] - q[0]) < 0.03  # tracking error of a moving arm, a few hundredths of a rad
    np.testing.assert_allclose(st["q"][1:], Q0[1:], atol=0.01)


def test_latest_command_wins(stream):
    stream.command(np.r_[Q0 + 0.02, np.zeros(5)], seq=1)
    stream.command(np.r_[Q0 - 0.02, np.zeros(5)], seq=2)
    st = stream.step()
    assert st["cmd_seq"] == 2
    np.testing.assert_allclose(st["a"][:5], Q0 - 0.02)  # the motor part is the command applied


def test_a_refused_command_is_reported_and_changes_nothing(stream):
    before = stream.step()
    stream.command(np.r_[Q0 + np.r_[0, 1.0, 0, 0, 0], np.zeros(5)], seq=7)  # J1 far beyond its limit
    st = stream.step()
    assert st["cmd_seq"] == -1 and "limit" in st["rejected"] and st["rejected_count"] == 1
    np.testing.assert_allclose(st["q"], before["q"], atol=1e-6)
    with pytest.raises(CommandError):
        stream.command(np.zeros(4))
    with pytest.raises(CommandError):
        stream.command(np.r_[np.nan, np.zeros(9)])


def test_watchdog_holds_a_silent_clients_arm(stream):
    _ramp(stream, 20)
    held = [stream.step() for _ in range(stream.conf.watchdog_steps + 1)]
    assert not held[0]["holding"] and held[-1]["holding"]
    for _ in range(10):  # the arm comes to rest under the hold
        stream.step()
    q = stream.step()["q"]
    later = [stream.step()["q"] for _ in range(20)]  # 1 s more
    assert max(np.max(np.abs(x - q)) for x in later) < 1e-3


def test_a_push_moves_the_arm_and_the_hold_brings_it_back(stream):
    before = stream.step()["q"]
    stream.push(np.r_[3.0, 0, 0, 0, 0])
    moved = stream.step()["q"]
    assert moved[0] - before[0] > 0.02
    for _ in range(40):
        st = stream.step()
    assert abs(st["q"][0] - before[0]) < 0.01 and st["pushes"] == 1
    with pytest.raises(CommandError, match="max_push"):
        stream.push(np.r_[100.0, 0, 0, 0, 0])


def test_a_force_on_the_hand_moves_it_while_it_acts_and_the_hold_brings_it_back(stream):
    """20 N along the chest's -z for 0.5 s (10 steps): the hand goes down while it acts (the
    servo resists, it does not win at once), then comes back within a few mm once it stops."""
    before = stream.step()["hand"]
    stream.push_force([0.0, 0.0, -20.0], 0.5)
    lows = []
    for _ in range(10):
        st = stream.step()
        lows.append(st["hand"][2])
    assert st["force_steps"] == 0 and min(lows) < before[2] - 0.005, (before, min(lows))
    for _ in range(40):
        st = stream.step()
    assert np.linalg.norm(st["hand"] - before) < 0.005 and st["pushes"] == 1
    assert not np.any(stream.sim.data.xfrc_applied)  # nothing left acting
    for bad, dur, what in (([0, 0, 1000.0], 0.5, "max_force"), ([0, 0, 1.0], 0.0, "duration_s"),
                           ([0, 0, 1.0], 99.0, "max_force_s"), ([0, np.nan, 1.0], 0.5, "force")):
        with pytest.raises(CommandError, match=what):
            stream.push_force(bad, dur)


def test_two_streams_on_the_same_commands_agree_to_the_bit():
    """The lockstep clock's promise: the same commands give the same states."""
    runs = []
    for _ in range(2):
        cfg = config.load(None, [])
        sim = Sim(cfg)
        sim.reset(Q0)
        s = SimStream(sim, cfg.stream)
        _ramp(s, 15)
        s.push(np.r_[0, 1.0, 0, 0, 0])
        runs.append(np.array([s.step()["a"] for _ in range(10)]))
    np.testing.assert_array_equal(runs[0], runs[1])
