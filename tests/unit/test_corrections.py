"""The corrector's pieces on data whose answer is known (shared/planning/corrections.py)."""

from __future__ import annotations

import numpy as np

from reach.shared.planning.corrections import dls_step, local_jacobian


def test_local_jacobian_recovers_a_linear_map():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(3, 5))
    q0 = rng.normal(size=5)
    q = q0 + 0.1 * rng.normal(size=(200, 5))
    hand = (q - q0) @ J.T + np.array([0.3, -0.1, 0.2]) + 1e-6 * rng.normal(size=(200, 3))
    assert np.allclose(local_jacobian(q, hand, q0), J, atol=1e-3)


def test_local_jacobian_ignores_an_offset_common_to_the_neighbours():
    """A decoder bias shared by the neighbours moves h0, not J."""
    rng = np.random.default_rng(1)
    J = rng.normal(size=(3, 5))
    q = 0.05 * rng.normal(size=(64, 5))
    a = local_jacobian(q, q @ J.T, np.zeros(5))
    b = local_jacobian(q, q @ J.T + 0.004, np.zeros(5))
    assert np.allclose(a, b, atol=1e-9)


def test_dls_step_solves_the_error_when_undamped_and_clips_its_size():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 5))
    e = np.array([0.01, -0.02, 0.005])
    dq = dls_step(J, e, 0.0, 10.0)
    assert np.allclose(J @ dq, e, atol=1e-12)
    small = dls_step(J, e, 0.0, 1e-3)
    assert np.isclose(np.max(np.abs(small)), 1e-3)
    assert np.allclose(small / np.linalg.norm(small), dq / np.linalg.norm(dq))  # same direction


def test_damping_shortens_the_step():
    J = np.eye(3, 5)
    e = np.array([0.01, 0.0, 0.0])
    assert np.linalg.norm(dls_step(J, e, 0.1, 1.0)) < np.linalg.norm(dls_step(J, e, 0.0, 1.0))


def test_a_step_that_overshoots_is_retried_at_half_its_length():
    """The map says the hand moves a third of what it really does, so the full step overshoots
    to twice the error: without backtracking the arm goes back and stops (no_progress); with it
    the halved steps converge."""
    from reach.shared.body import arm
    from reach.shared.config import CorrectConf
    from reach.shared.planning.corrections import Corrector

    rng = np.random.default_rng(3)
    lim = arm.LIMITS[:arm.N_ACTIVE]
    mid = lim.mean(axis=1)
    J = rng.normal(size=(3, 5)) * 0.3  # m/rad
    q_n = mid + 0.05 * rng.normal(size=(3000, 5))
    hand_n = (q_n - mid) @ J.T  # the map's forward model
    truth = 3.0 * J  # the arm's

    def execute(cmd):
        q = cmd[-1, :5]
        return q, (q - mid) @ truth.T

    q0 = mid.copy()
    target = truth @ (0.02 * np.ones(5) / np.sqrt(5))  # about a centimetre or two away
    ends = {}
    for backtrack in (0, 2):
        conf = CorrectConf(k=512, budget=12, backtrack=backtrack, tol_m=1e-4, max_step=0.5)
        tr = Corrector.from_samples(q_n, hand_n, conf, 0.05).run(q0, np.zeros(3), target, execute)
        ends[backtrack] = tr
    e0 = float(np.linalg.norm(target))
    assert ends[0].stopped == "no_progress" and ends[0].n == 2
    assert np.isclose(ends[0].final_error_m, e0, rtol=1e-6)  # back where it started
    assert ends[2].stopped == "within_tol" and ends[2].final_error_m <= 1e-4 < e0


def test_a_return_to_a_sensed_pose_past_a_limit_stays_inside_the_limits():
    """The arm against j1's stop is sensed a hair past its limit; a submovement back to that pose
    (the return to the best pose) must still be a command the sim takes (an E6 run ended on one
    1.3e-9 rad past the limit)."""
    from reach.shared.body import arm, sim
    from reach.shared.config import CorrectConf
    from reach.shared.planning.corrections import Corrector

    lim = arm.LIMITS[:arm.N_ACTIVE]
    rng = np.random.default_rng(4)
    q_n = lim.mean(axis=1) + 0.05 * rng.normal(size=(600, 5))
    corr = Corrector.from_samples(q_n, q_n[:, :3], CorrectConf(k=64), 0.05)
    q0 = np.array([0.4979, lim[1, 1], -0.0789, 1.2088, 0.0967])
    sensed = q0 + np.array([0.01, 1.26e-9, 0.0, -0.01, 0.0])  # past j1's upper limit
    cmd = corr.commands(q0, sensed)
    sim.validate_command(cmd, 0.05)  # raises CommandError when outside the limits
    assert cmd[-1, 1] == lim[1, 1] and np.all(cmd[:, :5] <= lim[:, 1]) and np.all(cmd[:, :5] >= lim[:, 0])
