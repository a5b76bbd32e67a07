"""Compiled inhibition of the arm's chain (numba): which neurons' predicted arm meets an obstacle.

Why compiled: with ``ae.vision = "arm"`` a neuron's body is about 20 points along shoulder -
elbow - wrist - hand (shared/planning/inhibition.py ``body_points``); on the eight-start map that is
tens of millions of points, and the numpy test over them (with its (Nc, K, 3) temporaries) took
0.4-1.2 s per scene on a 62,000-neuron map. The kernel walks each neuron's chain point by point,
skips an obstacle whose grown bounding box the point is outside, and stops at the first point
inside one, so it touches the points once and allocates nothing. It tests the same points as
``body_points`` with the same signed distances as ``shared/body/scene.py``
(tests/unit/test_arm_vision.py compares the masks).
"""

from __future__ import annotations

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


@numba.njit(cache=True, nogil=True)
def _signed_distance(kind, p, x, y, z):
    """Signed distance (m) of the point (x, y, z) to one obstacle (as Box / Sphere / Capsule do)."""
    if kind == 0:
        dx, dy, dz = abs(x - p[0]) - p[3], abs(y - p[1]) - p[4], abs(z - p[2]) - p[5]
        ox, oy, oz = max(dx, 0.0), max(dy, 0.0), max(dz, 0.0)
        return np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(dx, max(dy, dz)), 0.0)
    if kind == 1:
        return np.sqrt((x - p[0]) ** 2 + (y - p[1]) ** 2 + (z - p[2]) ** 2) - p[3]
    ax, ay, az = p[3] - p[0], p[4] - p[1], p[5] - p[2]
    L2 = ax * ax + ay * ay + az * az
    s = 0.0
    if L2 > 0.0:
        s = min(max(((x - p[0]) * ax + (y - p[1]) * ay + (z - p[2]) * az) / L2, 0.0), 1.0)
    cx, cy, cz = x - (p[0] + s * ax), y - (p[1] + s * ay), z - (p[2] + s * az)
    return np.sqrt(cx * cx + cy * cy + cz * cz) - p[6]


@numba.njit(cache=True, nogil=True)
def chain_inside(chain, shoulder, counts, kinds, params, bounds, grow, out):
    """out[i] = True when a point of neuron i's chain lies within ``grow`` m of an obstacle.

    chain (Nc, 3, 3) float32: elbow, wrist, hand per neuron (chest frame, m); shoulder (3,);
    counts (3,) int64: points per link (shoulder-elbow, elbow-wrist, wrist-hand), the points
    a + (s / n)(b - a) for s < n, and the hand at the end (as inhibition.body_points)."""
    nc, n_obs = chain.shape[0], kinds.shape[0]
    for i in range(nc):
        hit = False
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
                for o in range(n_obs):
                    if (x < bounds[o, 0] - grow or x > bounds[o, 3] + grow or y < bounds[o, 1] - grow
                            or y > bounds[o, 4] + grow or z < bounds[o, 2] - grow or z > bounds[o, 5] + grow):
                        continue
                    if _signed_distance(kinds[o], params[o], x, y, z) < grow:
                        hit = True
                        break
                if hit:
                    break
            if hit:
                break
            ax, ay, az = bx, by, bz
        out[i] = hit
