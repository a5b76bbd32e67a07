"""Execution of a planned joint path: a real arm needs a time law.

The decoded joint path (prefixed by the actual start) is parameterised by arc length and played
with a minimum-jerk time warp whose duration keeps every joint within its velocity limit.
Default mode first smooths the decoded path (Gaussian, sigma = plan.smooth_sigma neurons) with
its ends pinned, because decoder and grid jitter dominate the jerk (docs/measurements/planning.md).
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import arm, min_jerk

VEL = np.ascontiguousarray(arm.VEL_LIMITS[:arm.N_ACTIVE], np.float64)
FINE = 400  # samples of the trial duration that measures the peak joint speeds

_profiles: dict[int, np.ndarray] = {}  # n -> s(tau) at n samples (a plan's durations repeat)
_weights: dict[tuple[float, float], np.ndarray] = {}  # (sigma, truncate) -> the Gaussian's weights


def _kernels():
    """The compiled kernels, imported on first use (numba loads in about 0.4 s: a process that
    imports this module and never plays a path does not pay it)."""
    from reach.shared.planning import time_law_kernels
    return time_law_kernels


def profile(n: int) -> np.ndarray:
    """(n,) the minimum-jerk profile s(tau) at tau = linspace(0, 1, n), computed by numpy (cached)."""
    p = _profiles.get(n)
    if p is None:
        if len(_profiles) > 4096:
            _profiles.clear()
        p = _profiles[n] = np.ascontiguousarray(min_jerk.profile_expanded(np.linspace(0.0, 1.0, n))[0])
    return p


def gaussian_weights(sigma: float, truncate: float = 4.0) -> np.ndarray:
    """(2 r + 1,) scipy.ndimage.gaussian_filter1d's weights for sigma (neurons), r = int(truncate
    sigma + 0.5), by scipy's own arithmetic (its _gaussian_kernel1d), reversed as it correlates."""
    key = (float(sigma), float(truncate))
    w = _weights.get(key)
    if w is None:
        if len(_weights) > 64:
            _weights.clear()
        r = int(truncate * float(sigma) + 0.5)
        x = np.arange(-r, r + 1)
        phi = np.exp(-0.5 / (sigma * sigma) * x ** 2)
        w = _weights[key] = np.ascontiguousarray((phi / phi.sum())[::-1])
    return w


def _path(q: np.ndarray, columns: int | None, name: str) -> np.ndarray:
    """q as a C-contiguous float64 (L >= 1, columns) array, else ValueError naming it (the kernels
    do not check bounds)."""
    q = np.ascontiguousarray(q, np.float64)
    if q.ndim != 2 or len(q) < 1 or (columns is not None and q.shape[1] != columns):
        raise ValueError(f"{name} must be (L >= 1, {columns or 'K'}), got shape {q.shape}")
    return q


def smooth_path(q: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of a joint path (L, 5) along the path with both ends pinned: scipy's
    gaussian_filter1d (mode "nearest"), then s + (1 - lam) (q0 - s0) + lam (qL - sL), lam = 0..1
    along the path (compiled: time_law_kernels.smooth)."""
    if len(q) < 3 or sigma <= 0:
        return q
    q = _path(q, None, "q")
    out = np.empty_like(q)
    _kernels().smooth(q, gaussian_weights(float(sigma)), out)
    return out


def time_law(q: np.ndarray, dt: float, min_duration: float, vel_margin: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """Play a joint path (L, 5) by arc length with a minimum-jerk time warp.

    Returns u (T,) positions along the path in [0, L-1] (fractional path index) and the commands
    (T, 10) [q, qd] sampled every dt, starting and ending at rest; the duration is the shortest
    multiple of dt >= min_duration that keeps every joint under vel_margin x its velocity limit
    (measured at a trial duration of 1 s on FINE samples, then scaled: speed goes as 1 / T).
    Compiled: time_law_kernels.duration and .commands.
    """
    q = _path(q, VEL.size, "q")
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(min_duration) and min_duration >= 0
            and np.isfinite(vel_margin) and vel_margin > 0):
        raise ValueError(f"time law: dt ({dt}) and vel_margin ({vel_margin}) must be finite and > 0, "
                         f"min_duration ({min_duration}) finite and >= 0")
    if not np.isfinite(q).all():
        raise ValueError("time law: the joint path has a non-finite position")
    if len(q) == 1:
        q = np.vstack([q, q])
    s_knots = np.empty(len(q))
    k = _kernels()
    n = k.duration(q, s_knots, profile(FINE + 1), float(dt), float(min_duration), float(vel_margin), VEL)
    if n < 2:  # the kernel's duration over int64 (a margin or dt that makes it astronomically long)
        raise ValueError(f"time law: the duration at dt {dt} and vel_margin {vel_margin} is beyond any sample count")
    return k.commands(q, s_knots, profile(n), float(dt))


def along_path(u: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(T, K): each column of path (L, K) at the fractional path indices u (T,) (np.interp on
    0..L-1, compiled)."""
    path = _path(path, None, "path")
    out = np.empty((len(u), path.shape[1]))
    _kernels().along(np.ascontiguousarray(u, np.float64), path, out)
    return out
