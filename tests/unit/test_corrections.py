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
