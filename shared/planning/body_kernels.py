"""Compiled inhibition (numba): how far each neuron's predicted body lies from a scene's obstacles.

Why compiled: with ``ae.vision = "arm"`` a neuron's body is about 20 points along shoulder -
elbow - wrist - hand (shared/planning/inhibition.py ``body_points``); on the eight-start map that is
tens of millions of points, and the numpy test over them (with its (Nc, K, 3) temporaries) took
0.4-1.2 s per scene on a 62,000-neuron map. The kernel walks each neuron's chain point by point,
skips an obstacle whose grown bounding box the point is outside, and stops at the first point
closer than a floor, so it touches the points once and allocates nothing.

Why distances and not a mask: a plan around obstacles tries the clearance ladder's rungs
(shared/planning/reach_planner.py), each a mask of its own. One pass computes every neuron's
smallest distance below a cap (the ladder's largest margin + clearance; inf above it), and each
rung's mask is then ``distance < margin + clearance``: the same mask as a pass per rung (the
kernels compute the same signed distances for the same points and obstacles; an obstacle is
skipped only where its bounding box grown by the cap does not hold the point, which a point
below the cap always is inside), for the price of one. It tests the same points as
``body_points`` with the same signed distances as ``shared/body/scene.py``
(tests/unit/test_arm_vision.py compares the masks).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numba
import numpy as np

from reach.shared.body.scene import Box, Capsule, Scene, Sphere

BOX, SPHERE, CAPSULE = 0, 1, 2


def pack(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scene's obstacles as arrays for the kernel: kinds (n,) int64 (BOX | SPHERE | CAPSULE),
    params (n, 7) float64 (box: centre, half size; sphere: centre, radius; capsule: from, to,
    radius), bounds (n, 6) float64 (lo, hi of each one's bounding box, m)."""
    n = len(scene.obstacles)
    kinds, params, bounds = np.zeros(n, np.int64), np.zeros((n, 7)), np.zeros((n, 6))
    for i, o in enumerate(scene.obstacles):
        if isinstance(o, Box):
            c, h = np.asarray(o.centre, float), np.asarray(o.half_size, float)
            kinds[i], params[i, :6], bounds[i] = BOX, np.r_[c, h], np.r_[c - h, c + h]
        elif isinstance(o, Sphere):
            c = np.asarray(o.centre, float)
            kinds[i], params[i, :4], bounds[i] = SPHERE, np.r_[c, o.radius], np.r_[c - o.radius, c + o.radius]
        elif isinstance(o, Capsule):
            a, b = np.asarray(o.start, float), np.asarray(o.end, float)
            kinds[i], params[i] = CAPSULE, np.r_[a, b, o.radius]
            bounds[i] = np.r_[np.minimum(a, b) - o.radius, np.maximum(a, b) + o.radius]
        else:
            raise TypeError(f"unknown obstacle {type(o).__name__}")
    return kinds, params, bounds


# A scene's pass over the rows, split over the cores: the kernels hold no GIL, so threads run the
# row ranges at once (on this 2-core machine every mask of a new scene on E8's arm map in 0.59-0.75
# of one thread's time, docs/benchmarks.md section scene_masks_threads). Small maps run in the
# caller's thread.
THREADS = max(1, min(4, os.cpu_count() or 1))
MIN_SPLIT = 20_000  # rows below which a pass stays in one thread
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _forget_pool() -> None:
    """In a forked child: the parent's pool object without its threads, and perhaps its lock held
    by a thread that is not there; a pool and a lock of the child's own, made on first use."""
    global _pool, _pool_lock
    _pool, _pool_lock = None, threading.Lock()


os.register_at_fork(after_in_child=_forget_pool)


def split_rows(n: int, run: Callable[[int, int], None]) -> None:
    """run(lo, hi) over row ranges covering 0..n: on THREADS threads in 2 x THREADS ranges (an
    even share per core when the ranges cost unevenly) when n >= MIN_SPLIT, else at once here.
    Each range writes its own rows only, so the result is the same however it is split."""
    global _pool
    if THREADS == 1 or n < MIN_SPLIT:
        run(0, n)
        return
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(THREADS, thread_name_prefix="reach-scene")
        pool = _pool
    cuts = np.linspace(0, n, 2 * THREADS + 1).astype(np.int64)
    for f in [pool.submit(run, int(lo), int(hi)) for lo, hi in zip(cuts[:-1], cuts[1:]) if hi > lo]:
        f.result()


def caps_of(cap: float | np.ndarray, n: int) -> np.ndarray:
    """(n,) float64 m, each neuron's cap for the kernels: ``cap`` a float (the same for all) or
    (n,) per neuron (a clearance grown by each neuron's own body error, plan.error_ladder)."""
    caps = np.ascontiguousarray(np.broadcast_to(np.asarray(cap, np.float64), (int(n),)))
    if np.isnan(caps).any():
        raise ValueError("cap: NaN")
    return caps


@numba.njit(cache=True, nogil=True, inline="always")
def signed_distance(kinds, params, o, x, y, z):
    """Signed distance (m) of the point (x, y, z) to obstacle o (as Box / Sphere / Capsule do).
    It reads params[o, j] one by one: a row view (params[o]) per call cost more than the test."""
    kind = kinds[o]
    if kind == 0:
        dx = abs(x - params[o, 0]) - params[o, 3]
        dy = abs(y - params[o, 1]) - params[o, 4]
        dz = abs(z - params[o, 2]) - params[o, 5]
        ox, oy, oz = max(dx, 0.0), max(dy, 0.0), max(dz, 0.0)
        return np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(dx, max(dy, dz)), 0.0)
    if kind == 1:
        return np.sqrt((x - params[o, 0]) ** 2 + (y - params[o, 1]) ** 2 + (z - params[o, 2]) ** 2) - params[o, 3]
    ax, ay, az = params[o, 3] - params[o, 0], params[o, 4] - params[o, 1], params[o, 5] - params[o, 2]
    L2 = ax * ax + ay * ay + az * az
    s = 0.0
    if L2 > 0.0:
        s = min(max(((x - params[o, 0]) * ax + (y - params[o, 1]) * ay + (z - params[o, 2]) * az) / L2, 0.0), 1.0)
    cx, cy, cz = x - (params[o, 0] + s * ax), y - (params[o, 1] + s * ay), z - (params[o, 2] + s * az)
    return np.sqrt(cx * cx + cy * cy + cz * cz) - params[o, 6]


@numba.njit(cache=True, nogil=True, inline="always")
def bbox_gap(bounds, o, x, y, z):
    """Euclidean distance (m) from (x, y, z) to obstacle o's bounding box (0 inside it): a lower
    bound of the point's distance to the obstacle."""
    dx = max(bounds[o, 0] - x, 0.0, x - bounds[o, 3])
    dy = max(bounds[o, 1] - y, 0.0, y - bounds[o, 4])
    dz = max(bounds[o, 2] - z, 0.0, z - bounds[o, 5])
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, nogil=True, inline="always")
def _point_distance(x, y, z, kinds, params, bounds, cap, best):
    """min(best, the signed distance of (x, y, z) to each obstacle whose bounding box grown by
    ``cap`` holds the point): the others are farther than cap, so they cannot be below it."""
    for o in range(kinds.shape[0]):
        if (x < bounds[o, 0] - cap or x > bounds[o, 3] + cap or y < bounds[o, 1] - cap
                or y > bounds[o, 4] + cap or z < bounds[o, 2] - cap or z > bounds[o, 5] + cap):
            continue
        v = signed_distance(kinds, params, o, x, y, z)
        if v < best:
            best = v
    return best


@numba.njit(cache=True, nogil=True)
def points_distance(pts, kinds, params, bounds, caps, floor, out):
    """out[i] = the smallest signed distance (m) of neuron i's points to an obstacle when it is
    below ``caps[i]``, else inf; it stops at the first below ``floor`` (the neuron is then inhibited
    at every clearance asked of it). pts (Nc, K, 3) float32, chest frame m; caps (Nc,) float64 m."""
    for i in range(pts.shape[0]):
        best, cap = np.inf, caps[i]
        for k in range(pts.shape[1]):
            best = _point_distance(np.float64(pts[i, k, 0]), np.float64(pts[i, k, 1]), np.float64(pts[i, k, 2]),
                                   kinds, params, bounds, cap, best)
            if best < floor:
                break
        out[i] = best if best < cap else np.inf


@numba.njit(cache=True, nogil=True)
def chain_distance(chain, shoulder, counts, kinds, params, bounds, caps, floor, out):
    """points_distance of each neuron's chain (the points of inhibition.body_points), without them.

    chain (Nc, 3, 3) float32: elbow, wrist, hand per neuron (chest frame, m); shoulder (3,);
    counts (3,) int64: points per link (shoulder-elbow, elbow-wrist, wrist-hand), the points
    a + (s / n)(b - a) for s < n, and the hand at the end (as inhibition.body_points); caps (Nc,)
    float64 m, each neuron's cap."""
    for i in range(chain.shape[0]):
        best, cap = np.inf, caps[i]
        ax, ay, az = shoulder[0], shoulder[1], shoulder[2]
        for link in range(4):
            if link < 3:
                bx, by, bz = np.float64(chain[i, link, 0]), np.float64(chain[i, link, 1]), np.float64(chain[i, link, 2])
                n = counts[link]
            else:  # the hand itself, the chain's last point
                bx, by, bz, n = ax, ay, az, 1
            for s in range(n):
                # float32 arithmetic as body_points does it, then the test in float64
                t = np.float32(s) / np.float32(n)
                x = np.float64(np.float32(ax) + t * (np.float32(bx) - np.float32(ax)))
                y = np.float64(np.float32(ay) + t * (np.float32(by) - np.float32(ay)))
                z = np.float64(np.float32(az) + t * (np.float32(bz) - np.float32(az)))
                best = _point_distance(x, y, z, kinds, params, bounds, cap, best)
                if best < floor:
                    break
            if best < floor:
                break
            ax, ay, az = bx, by, bz
        out[i] = best if best < cap else np.inf
