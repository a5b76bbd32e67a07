"""Kinematics, the babbling arc and the oracle (shared/body/kinematics.py, task.py, oracle.py)."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared.body import arm, kinematics
from reach.shared.babbling import oracle, task
from reach.shared.config import Config

CFG = Config()
LIM = arm.LIMITS[:5]


def _in_limits(q: np.ndarray, margin: float = 0.0) -> bool:
    return bool(np.all(q >= LIM[:, 0] + margin - 1e-12) and np.all(q <= LIM[:, 1] - margin + 1e-12))


@pytest.fixture(scope="module")
def starts8() -> np.ndarray:
    return task.start_poses(CFG, 8)


# ------------------------------------------------------------------------------------ kinematics
def test_fk_at_zero_hangs_below_shoulder():
    sh = arm.ORIGINS[0]
    expect = sh + arm.ORIGINS[2] + arm.ORIGINS[3] + arm.ORIGINS[4] + arm.HAND_OFFSET
    np.testing.assert_allclose(kinematics.fk_hand(np.zeros(5)), expect, atol=1e-12)
    pts = kinematics.joint_positions(np.zeros(5))
    assert pts.shape == (6, 3)
    np.testing.assert_allclose(pts[0], sh)
    np.testing.assert_allclose(pts[-1], expect, atol=1e-12)


def test_fk_elbow_90_points_forearm_forward():
    q = np.array([0.0, 0.0, 0.0, np.pi / 2, 0.0])
    pts = kinematics.joint_positions(q)
    elbow, wrist = pts[2], pts[3]
    np.testing.assert_allclose(wrist - elbow, [0.27747, 0.0, 0.0], atol=1e-12)
    # the hand offset turns with the forearm: 0.12 m further forward, 0.03 m up
    np.testing.assert_allclose(pts[-1] - wrist, [0.12, 0.0, 0.03], atol=1e-12)


def test_fk_shoulder_pitch_90_swings_arm_forward():
    q = np.array([np.pi / 2, 0.0, 0.0, 0.0, 0.0])
    hand = kinematics.fk_hand(q)
    assert hand[0] > 0.6 and abs(hand[2] - arm.ORIGINS[0][2]) < 0.05


def test_fk_vectorised():
    rng = np.random.default_rng(0)
    q = rng.uniform(LIM[:, 0], LIM[:, 1], size=(4, 3, 5))
    out = kinematics.fk_hand(q)
    assert out.shape == (4, 3, 3)
    np.testing.assert_allclose(out[2, 1], kinematics.fk_hand(q[2, 1]))
    assert kinematics.joint_positions(q).shape == (4, 3, 6, 3)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    eps = 1e-6
    for q in rng.uniform(LIM[:, 0], LIM[:, 1], size=(20, 5)):
        J = kinematics.jacobian(q)
        assert J.shape == (3, 5)
        num = np.stack([(kinematics.fk_hand(q + eps * e) - kinematics.fk_hand(q - eps * e)) / (2 * eps)
                        for e in np.eye(5)], axis=1)
        np.testing.assert_allclose(J, num, atol=1e-8)


# ------------------------------------------------------------------------------------------ task
def test_arc_points_and_distance():
    p = task.arc_point(CFG, 0.0)
    np.testing.assert_allclose(p, np.array(CFG.task.arc_centre) + [CFG.task.arc_radius, 0, 0])
    degs = np.linspace(CFG.task.arc_deg_min, CFG.task.arc_deg_max, 50)
    pts = task.arc_points(CFG.task, degs)
    assert pts.shape == (50, 3)
    np.testing.assert_allclose(task.distance_to_arc(CFG, pts), 0.0, atol=1e-12)
    np.testing.assert_allclose(task.arc_deg_of(CFG, pts), degs, atol=1e-9)
    # 3 cm above the arc
    np.testing.assert_allclose(task.distance_to_arc(CFG, pts + [0, 0, 0.03]), 0.03, atol=1e-12)
    # beyond an end: the distance to the end point
    end = task.arc_point(CFG, CFG.task.arc_deg_max)
    beyond = task.arc_point(CFG, CFG.task.arc_deg_max + 30.0)
    np.testing.assert_allclose(task.distance_to_arc(CFG, beyond), np.linalg.norm(beyond - end))
    assert task.distance_to_arc(CFG, np.ones((2, 4, 3))).shape == (2, 4)


def test_start_degs():
    np.testing.assert_allclose(task.start_degs(CFG, 1), [CFG.task.fixed_start_deg])
    d8 = task.start_degs(CFG, 8)
    assert len(d8) == 8 and d8[0] == CFG.task.arc_deg_min and d8[-1] == CFG.task.arc_deg_max
    np.testing.assert_allclose(np.diff(d8), np.diff(d8)[0])


def test_start_poses_on_arc(starts8):
    for n, q in ((1, task.start_poses(CFG, 1)), (8, starts8)):
        assert q.shape == (n, 5)
        hand = kinematics.fk_hand(q)
        np.testing.assert_allclose(hand, task.arc_points(CFG, task.start_degs(CFG, n)), atol=1e-3)
        assert _in_limits(q, oracle.LIMIT_MARGIN)


def test_sample_goal_degs_uniform_on_arc():
    d = task.sample_goal_degs(np.random.default_rng(3), CFG, 5000)
    assert d.min() >= CFG.task.arc_deg_min and d.max() <= CFG.task.arc_deg_max
    assert abs(d.mean() - (CFG.task.arc_deg_min + CFG.task.arc_deg_max) / 2) < 1.5


# -------------------------------------------------------------------------------------------- IK
def test_ik_reaches_arc_goals(starts8):
    rng = np.random.default_rng(4)
    goals = task.arc_points(CFG, task.sample_goal_degs(rng, CFG, 200))
    seeds = starts8[rng.integers(0, 8, size=200)]
    for g, s in zip(goals[:40], seeds[:40]):  # the single-target path
        q = oracle.ik(g, s)
        assert np.linalg.norm(kinematics.fk_hand(q) - g) < 1e-4
        assert _in_limits(q, oracle.LIMIT_MARGIN)
    q, err = oracle.ik_batch(goals, seeds, posture=seeds)  # the vectorised path
    assert np.all(err < 1e-4)
    np.testing.assert_allclose(np.linalg.norm(kinematics.fk_hand(q) - goals, axis=1), err, atol=1e-12)
    assert _in_limits(q, oracle.LIMIT_MARGIN)


def test_ik_unreachable_reports_distance():
    target = arm.ORIGINS[0] + np.array([2.0, 0.0, 0.0])
    with pytest.raises(oracle.Unreachable) as info:
        oracle.ik(target, np.zeros(5))
    # the arm reaches about 0.68 m, so about 1.3 m remain
    assert 1.2 < info.value.distance < 1.5
    assert f"{info.value.distance:.4f} m" in str(info.value)
    assert isinstance(info.value, ValueError)


# ---------------------------------------------------------------------------------- trajectories
def test_min_jerk_ends_and_velocities():
    q0, q1 = np.zeros(5), np.array([0.5, -0.3, 0.2, 1.0, 0.1])
    q, qd = oracle.min_jerk(q0, q1, 2.0, 0.05)
    assert q.shape == qd.shape == (41, 5)
    np.testing.assert_allclose(q[0], q0)
    np.testing.assert_allclose(q[-1], q1)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    # analytic velocities vs central differences on a fine grid
    qf, qdf = oracle.min_jerk(q0, q1, 2.0, 1e-4)
    num = (qf[2:] - qf[:-2]) / 2e-4
    np.testing.assert_allclose(qdf[1:-1], num, atol=1e-6)


def test_via_trajectory_ends_and_velocities():
    q0, q1 = np.deg2rad([20, -10, 10, 70, 0.0]), np.deg2rad([25, 5, -20, 80, 2.0])
    via = np.array([[0.2, -0.1, 0.3, -0.2, 0.1], [-0.1, 0.2, 0.1, 0.3, -0.2]])
    q, qd = oracle.via_trajectory(q0, q1, via, 3.0, 1e-4)
    np.testing.assert_allclose(q[[0, -1]], [q0, q1], atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(qd[1:-1], (q[2:] - q[:-2]) / 2e-4, atol=1e-5)
    assert np.abs(q - oracle.min_jerk(q0, q1, 3.0, 1e-4)[0]).max() > 0.1  # the variation is there


def test_via_trajectory_stays_in_limits():
    q0 = np.deg2rad([20, 20, 80, 5, 0.0])  # J1, J2 near their upper limits, J3 near its lower
    q1 = np.deg2rad([30, 15, 70, 10, 10.0])
    q, _ = oracle.via_trajectory(q0, q1, np.array([0.5, 0.5, 0.5, -0.5, -0.5]), 2.0, 0.01)
    assert _in_limits(q, oracle.LIMIT_MARGIN)


def test_duration_for_respects_velocity_limits():
    q0, q1 = np.zeros(5), np.array([1.5, 0.0, 0.0, 0.0, 0.0])
    d = oracle.duration_for(q0, q1, None, CFG)
    # min-jerk peak speed 1.875 * 1.5 / T must stay within 30 deg/s
    assert d == pytest.approx(np.ceil(1.875 * 1.5 / arm.VEL_LIMITS[0] / CFG.task.dt) * CFG.task.dt)
    assert oracle.duration_for(q0, q0 + 0.01, None, CFG) == CFG.task.min_duration_s
    assert abs(d / CFG.task.dt - round(d / CFG.task.dt)) < 1e-9


# ----------------------------------------------------------------------------------------- plans
def _check_plan(p: oracle.OraclePlan, q_start: np.ndarray, goal: np.ndarray) -> None:
    n = int(round(p.duration / CFG.task.dt)) + 1
    assert p.cmd.shape == (n, 10) and p.duration >= CFG.task.min_duration_s
    np.testing.assert_allclose(p.q[0], q_start, atol=1e-12)
    np.testing.assert_allclose(p.q[-1], p.q_goal, atol=1e-12)
    np.testing.assert_allclose(p.qd[[0, -1]], 0.0, atol=1e-12)
    assert np.linalg.norm(kinematics.fk_hand(p.q_goal) - goal) < 1e-4
    assert _in_limits(p.q)
    assert np.all(np.abs(p.qd) <= arm.VEL_LIMITS[:5] * (1 + 1e-9))


def test_babble_and_oracle_plans(starts8):
    rng = np.random.default_rng(5)
    goals = task.sample_goals(rng, CFG, 24)
    for i, g in enumerate(goals):
        s = starts8[i % 8]
        _check_plan(oracle.babble_plan(rng, CFG, s, g), s, g)
        p = oracle.oracle_plan(CFG, s, g)
        _check_plan(p, s, g)
        assert np.all(p.via == 0)


def test_babble_plan_reproducible(starts8):
    g = task.arc_point(CFG, 10.0)
    a = oracle.babble_plan(np.random.default_rng(9), CFG, starts8[0], g)
    b = oracle.babble_plan(np.random.default_rng(9), CFG, starts8[0], g)
    c = oracle.babble_plan(np.random.default_rng(10), CFG, starts8[0], g)
    np.testing.assert_array_equal(a.cmd, b.cmd)
    assert a.cmd.shape != c.cmd.shape or np.abs(a.cmd - c.cmd).max() > 1e-3


def test_babble_plans_batch_matches_sequential(starts8):
    goals = task.sample_goals(np.random.default_rng(6), CFG, 6)
    seq_rng, batch_rng = np.random.default_rng(11), np.random.default_rng(11)
    seq = [oracle.babble_plan(seq_rng, CFG, starts8[i], g) for i, g in enumerate(goals)]
    bat = oracle.babble_plans(batch_rng, CFG, starts8[:6], goals)
    for a, b in zip(seq, bat):
        assert b is not None and a.cmd.shape == b.cmd.shape
        np.testing.assert_allclose(a.cmd, b.cmd, atol=1e-6)


def test_several_via_points(starts8):
    cfg = Config()
    cfg.babble.via_points = 3
    p = oracle.babble_plan(np.random.default_rng(2), cfg, starts8[3], task.arc_point(cfg, -20.0))
    assert p.via.shape == (3, 5)
    _check_plan(p, starts8[3], task.arc_point(cfg, -20.0))
