"""Execution of a planned joint path: a real arm needs a time law.

The decoded joint path (prefixed by the actual start) is parameterised by arc length and played
with a minimum-jerk time warp whose duration keeps every joint within its velocity limit.
Default mode first smooths the decoded path (Gaussian, sigma = plan.smooth_sigma neurons) with
its ends pinned, because decoder and grid jitter dominate the jerk (docs/measurements/planning.md).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from reach.shared.body import arm, min_jerk

VEL = arm.VEL_LIMITS[:arm.N_ACTIVE]


def smooth_path(q: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of a joint path (L, 5) along the path with both ends pinned."""
    if len(q) < 3 or sigma <= 0:
        return q
    s = gaussian_filter1d(q, sigma, axis=0, mode="nearest")
    lam = np.linspace(0.0, 1.0, len(q))[:, None]
    return s + (1 - lam) * (q[0] - s[0]) + lam * (q[-1] - s[-1])


def time_law(q: np.ndarray, dt: float, min_duration: float, vel_margin: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """Play a joint path (L, 5) by arc length with a minimum-jerk time warp.

    Returns u (T,) positions along the path in [0, L-1] (fractional path index) and the commands
    (T, 10) [q, qd] sampled every dt, starting and ending at rest; the duration is the shortest
    multiple of dt >= min_duration that keeps every joint under vel_margin x its velocity limit.
    """
    q = np.asarray(q, np.float64)
    if len(q) == 1:
        q = np.vstack([q, q])
    seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
    s_knots = np.concatenate([[0.0], np.cumsum(seg)])
    total = s_knots[-1]
    idx = np.arange(len(q), dtype=np.float64)

    def sample(T: float) -> tuple[np.ndarray, np.ndarray]:
        n = max(int(np.ceil(T / dt - 1e-9)), 1) + 1
        tau = np.linspace(0.0, 1.0, n)
        s = total * min_jerk.profile_expanded(tau)[0]
        u = np.interp(s, s_knots, idx) if total > 0 else np.zeros(n)
        qs = np.stack([np.interp(u, idx, q[:, j]) for j in range(q.shape[1])], axis=1)
        return u, qs

    # speed scales as 1/T: measure at a fine trial duration, then scale
    T0 = 1.0
    fine = 400
    tau = np.linspace(0, 1, fine + 1)
    s = total * min_jerk.profile_expanded(tau)[0]
    u_f = np.interp(s, s_knots, idx) if total > 0 else np.zeros_like(s)
    q_f = np.stack([np.interp(u_f, idx, q[:, j]) for j in range(q.shape[1])], axis=1)
    peak = np.abs(np.diff(q_f, axis=0)).max(axis=0) * fine / T0  # rad/s at T0
    T = max(min_duration, float(np.max(peak / (vel_margin * VEL))) * T0)
    T = np.ceil(T / dt - 1e-9) * dt
    u, qs = sample(T)
    qd = np.gradient(qs, dt, axis=0)
    qd[0] = qd[-1] = 0.0
    return u, np.hstack([qs, qd])
