"""shared/planning/time_law.py runs in compiled kernels (time_law_kernels.py): its smoothing, time
law and predicted path must be bit-identical to the numpy / scipy code they replaced, which is kept
here as the reference (stored plans and the replay baseline's commands must not change)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from reach.shared.body import arm, min_jerk
from reach.shared.planning import time_law as T

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]


def smooth_ref(q: np.ndarray, sigma: float) -> np.ndarray:
    if len(q) < 3 or sigma <= 0:
        return q
    s = gaussian_filter1d(q, sigma, axis=0, mode="nearest")
    lam = np.linspace(0.0, 1.0, len(q))[:, None]
    return s + (1 - lam) * (q[0] - s[0]) + lam * (q[-1] - s[-1])


def time_law_ref(q: np.ndarray, dt: float, min_duration: float, vel_margin: float = 0.9):
    q = np.asarray(q, np.float64)
    if len(q) == 1:
        q = np.vstack([q, q])
    seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
    s_knots = np.concatenate([[0.0], np.cumsum(seg)])
    total = s_knots[-1]
    idx = np.arange(len(q), dtype=np.float64)

    def sample(T_: float):
        n = max(int(np.ceil(T_ / dt - 1e-9)), 1) + 1
        tau = np.linspace(0.0, 1.0, n)
        s = total * min_jerk.profile_expanded(tau)[0]
        u = np.interp(s, s_knots, idx) if total > 0 else np.zeros(n)
        return u, np.stack([np.interp(u, idx, q[:, j]) for j in range(q.shape[1])], axis=1)

    tau = np.linspace(0, 1, 401)
    s = total * min_jerk.profile_expanded(tau)[0]
    u_f = np.interp(s, s_knots, idx) if total > 0 else np.zeros_like(s)
    q_f = np.stack([np.interp(u_f, idx, q[:, j]) for j in range(q.shape[1])], axis=1)
    peak = np.abs(np.diff(q_f, axis=0)).max(axis=0) * 400 / 1.0
    T_ = max(min_duration, float(np.max(peak / (vel_margin * VEL))) * 1.0)
    T_ = np.ceil(T_ / dt - 1e-9) * dt
    u, qs = sample(T_)
    qd = np.gradient(qs, dt, axis=0)
    qd[0] = qd[-1] = 0.0
    return u, np.hstack([qs, qd])


def paths(n: int, seed: int):
    """Random joint paths (L, 5) of 1..150 rows: smooth walks of three step sizes, some with a
    zero-length segment (repeated knots in the interpolation) and some constant (no motion)."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        L = int(rng.integers(1, 150))
        q = np.cumsum(rng.normal(0, rng.choice([0.003, 0.03, 0.3]), (L, 5)), axis=0) + rng.uniform(-1, 1, 5)
        if k % 7 == 0 and L > 3:
            q[2] = q[1]
        if k % 11 == 0:
            q[:] = q[0]
        yield q


@pytest.mark.parametrize("sigma", [2.0, 0.7, 5.0])
def test_smoothing_is_scipys_to_the_bit(sigma):
    for q in paths(300, 1):
        assert np.array_equal(T.smooth_path(q, sigma), smooth_ref(q, sigma))


@pytest.mark.parametrize("dt, min_duration", [(0.05, 1.0), (0.01, 0.5), (0.05, 0.0)])
def test_time_law_and_the_path_along_it_are_numpys_to_the_bit(dt, min_duration):
    rng = np.random.default_rng(2)
    for q in paths(500, 3):
        u0, c0 = time_law_ref(q, dt, min_duration)
        u1, c1 = T.time_law(q, dt, min_duration)
        assert u1.shape == u0.shape and np.array_equal(u1, u0) and np.array_equal(c1, c0)
        hand = rng.normal(size=(max(len(q), 2), 3))
        ref = np.stack([np.interp(u0, np.arange(len(hand), dtype=np.float64), hand[:, j]) for j in range(3)], axis=1)
        assert np.array_equal(T.along_path(u0, hand), ref)


def test_time_law_keeps_under_the_velocity_limits_and_ends_at_rest():
    """On paths with steps like a decoded plan's (<= 0.03 rad per neuron, here a random walk) the
    commands stay under the joints' limits; the central differences of a coarser path can exceed the
    90 % margin the duration is chosen by (measured on random 0.3 rad steps: up to 1.07 x the
    limit), which the bit-identity above keeps as it was."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = np.cumsum(rng.normal(0, rng.choice([0.003, 0.03]), (int(rng.integers(2, 150)), 5)), axis=0)
        _, cmd = T.time_law(q, 0.05, 1.0)
        qd = cmd[:, 5:]
        assert (np.abs(qd) <= VEL).all()
        assert not qd[0].any() and not qd[-1].any()
        assert np.array_equal(cmd[0, :5], q[0]) and np.allclose(cmd[-1, :5], q[-1], atol=1e-12)


def test_bad_input_is_refused_by_name_not_read_out_of_bounds():
    """The kernels check no bounds: the wrappers refuse what the numpy code refused (an empty path,
    the wrong number of joints, non-finite times) with a ValueError naming it."""
    q = np.zeros((4, 5))
    q[-1] += 0.2
    for bad in (np.zeros((0, 5)), np.zeros((4, 6)), np.zeros(5)):
        with pytest.raises(ValueError, match="q must be"):
            T.time_law(bad, 0.05, 1.0)
    for dt, md, vm in ((0.0, 1.0, 0.9), (np.nan, 1.0, 0.9), (0.05, np.inf, 0.9), (0.05, -1.0, 0.9), (0.05, 1.0, 0.0)):
        with pytest.raises(ValueError, match="time law"):
            T.time_law(q, dt, md, vm)
    with pytest.raises(ValueError, match="beyond any sample count"):
        T.time_law(q, 0.05, 1.0, 1e-20)
    with pytest.raises(ValueError, match="non-finite"):
        T.time_law(np.vstack([q, [np.inf] * 5]), 0.05, 1.0)
    with pytest.raises(ValueError, match="path must be"):
        T.along_path(np.zeros(3), np.zeros((0, 3)))
    # a nan position along the path is numpy's nan, not a neighbour's value
    hand = np.array([[0.0, 1, 2], [0.0, 1, 2], [1, 2, 3]])
    assert np.isnan(T.along_path(np.array([np.nan, 0.5]), hand)[0]).all()
    assert np.array_equal(T.along_path(np.array([0.5]), hand), [[0.0, 1, 2]])
    # the weights' cache tells the truncation apart
    assert T.gaussian_weights(2.0, 3.0).size == 13 and T.gaussian_weights(2.0).size == 17
