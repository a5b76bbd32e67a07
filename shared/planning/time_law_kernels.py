"""Compiled kernels of the time law (numba): smoothing, the minimum-jerk time warp and the predicted
hand path of a plan, in one call without the GIL.

Why compiled: on the eight-start model these steps are a few dozen numpy calls on arrays of tens
of rows, 0.47 ms of a 2.9 ms plan (median over 300 held-out goals, each planned once), nearly all
of it interpreter overhead, and they hold the GIL, so concurrent plans could not overlap them.
The kernels repeat numpy's and scipy's arithmetic operation for operation (scipy's symmetric
correlation for the Gaussian, numpy's interp, linspace, norm and gradient), and take the
minimum-jerk profile and the Gaussian's weights computed by numpy (its power function is
vectorised and differs from C's pow in the last bit for about 6 % of arguments on this machine),
so their results are bit-identical to the numpy code they replaced (tests/unit/test_time_law.py
compares them with it on random paths).

Compiled on first use and cached on disk (``cache=True``) like shared/planning/kernels.py.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def smooth(q, w, out):
    """Gaussian smoothing of q (L, J) along axis 0 with both ends pinned, into out (L, J).

    w: (2 r + 1,) the symmetric weights (time_law.gaussian_weights). scipy's correlate1d with
    mode "nearest", in its order of operations (centre first, then the pairs from the outermost
    in), then time_law.smooth_path's pinning s + (1 - lam) (q0 - s0) + lam (qL - sL)."""
    L, J = q.shape
    r = (w.size - 1) // 2
    for j in range(J):
        for i in range(L):
            acc = q[i, j] * w[r]
            for k in range(-r, 0):
                lo = min(max(i + k, 0), L - 1)
                hi = min(max(i - k, 0), L - 1)
                acc += (q[lo, j] + q[hi, j]) * w[r + k]
            out[i, j] = acc
    div = L - 1
    step = 1.0 / div
    d0 = np.empty(J)
    d1 = np.empty(J)
    for j in range(J):
        d0[j] = q[0, j] - out[0, j]
        d1[j] = q[L - 1, j] - out[L - 1, j]
    for i in range(L):
        lam = 1.0 if i == L - 1 else i * step
        for j in range(J):
            out[i, j] = out[i, j] + (1.0 - lam) * d0[j] + lam * d1[j]


@numba.njit(cache=True, nogil=True)
def _interp_index(x, xp):
    """The interval numpy's interp uses for x in xp (ascending, repeats allowed): j with
    xp[j] <= x < xp[j + 1], the last j of a run of repeats; -1 below, xp.size - 1 at or above the end."""
    n = xp.size
    if x < xp[0]:
        return -1
    if x >= xp[n - 1]:
        return n - 1
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if x >= xp[mid]:
            lo = mid
        else:
            hi = mid
    return lo


@numba.njit(cache=True, nogil=True)
def interp(x, xp, fp):
    """np.interp(x, xp, fp) for one x: numpy's formula, fp[j] where x equals xp[j], else the slope
    (fp[j+1] - fp[j]) / (xp[j+1] - xp[j]) times (x - xp[j]) plus fp[j] (from j + 1 where that is nan)."""
    if np.isnan(x):
        return x  # numpy's answer for a nan position
    n = xp.size
    j = _interp_index(x, xp)
    if j < 0:
        return fp[0]
    if j >= n - 1:
        return fp[n - 1]
    if x == xp[j]:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    y = slope * (x - xp[j]) + fp[j]
    if np.isnan(y):
        y = slope * (x - xp[j + 1]) + fp[j + 1]
        if np.isnan(y) and fp[j] == fp[j + 1]:
            y = fp[j]
    return y


@numba.njit(cache=True, nogil=True)
def _warp(q, idx, s_knots, total, prof, u, qs):
    """u (n,) and qs (n, J): the path q (L, J) played by arc length on the minimum-jerk profile
    prof (n,) (s(tau) at n samples of tau in [0, 1]; time_law's sample())."""
    J = q.shape[1]
    for i in range(prof.size):
        u[i] = interp(total * prof[i], s_knots, idx) if total > 0 else 0.0
        for j in range(J):
            qs[i, j] = interp(u[i], idx, q[:, j])


@numba.njit(cache=True, nogil=True)
def _index(L):
    idx = np.empty(L)
    for i in range(L):
        idx[i] = i
    return idx


@numba.njit(cache=True, nogil=True)
def duration(q, s_knots, prof_fine, dt, min_duration, vel_margin, vel):
    """The time law's sample count n for a path q (L >= 2, J): the shortest multiple of dt >=
    min_duration that keeps every joint under vel_margin x vel (J,) rad/s, measured on the profile
    prof_fine (fine + 1,) at a trial duration of 1 s (speed goes as 1 / T); -1 when that duration
    is not finite or beyond 2^40 samples. Writes the arc-length
    knots s_knots (L,) (cumulative Euclidean segment lengths, numpy's order of sums)."""
    L, J = q.shape
    s_knots[0] = 0.0
    for i in range(1, L):
        acc = 0.0
        for j in range(J):
            d = q[i, j] - q[i - 1, j]
            acc = d * d if j == 0 else acc + d * d
        s_knots[i] = s_knots[i - 1] + math.sqrt(acc)
    fine = prof_fine.size - 1
    uf = np.empty(fine + 1)
    qf = np.empty((fine + 1, J))
    _warp(q, _index(L), s_knots, s_knots[L - 1], prof_fine, uf, qf)
    T = -np.inf
    for j in range(J):
        peak = 0.0
        for i in range(fine):
            peak = max(peak, abs(qf[i + 1, j] - qf[i, j]))
        T = max(T, peak * fine / 1.0 / (vel_margin * vel[j]))
    T = max(min_duration, T * 1.0)
    if not T / dt < 2.0 ** 40:  # nan, inf or beyond any sample count: math.ceil's int would be undefined
        return -1
    T = math.ceil(T / dt - 1e-9) * dt
    return max(int(math.ceil(T / dt - 1e-9)), 1) + 1


@numba.njit(cache=True, nogil=True)
def commands(q, s_knots, prof, dt):
    """(u (n,), commands (n, 2 J) [q, qd]): the path q (L, J) with knots s_knots (L,) sampled every
    dt on the profile prof (n,); qd by central differences, 0 at both ends (np.gradient's interior)."""
    L, J = q.shape
    n = prof.size
    u = np.empty(n)
    cmd = np.empty((n, 2 * J))
    qs = cmd[:, :J]  # the positions, written in place
    _warp(q, _index(L), s_knots, s_knots[L - 1], prof, u, qs)
    for j in range(J):
        cmd[0, J + j] = 0.0
        cmd[n - 1, J + j] = 0.0
        for i in range(1, n - 1):
            cmd[i, J + j] = (qs[i + 1, j] - qs[i - 1, j]) / (2.0 * dt)
    return u, cmd


@numba.njit(cache=True, nogil=True)
def along(u, path, out):
    """out (T, K): each column of path (L, K) at the fractional path indices u (T,) (np.interp on
    0..L-1)."""
    K = path.shape[1]
    idx = _index(path.shape[0])
    for t in range(u.size):
        for k in range(K):
            out[t, k] = interp(u[t], idx, path[:, k])
