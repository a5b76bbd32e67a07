"""The arm's shape around the points the map learned (``plan.body = "template"``, ae.vision = arm).

With ``plan.body = "points"`` (the default) a neuron is inhibited when one of its predicted points
(shared/planning/inhibition.py ``body_points``: shoulder - elbow - wrist - hand) lies within margin +
clearance of an obstacle: the clearance has to stand for the body's whole extent around a thin
chain. The palm is a box 9 cm wide and 4 cm thick (shared/body/robot.py ``PALM_HALF_M``) that the
chain runs along the middle of, so a clearance small enough for the plan to reach a goal near an
obstacle lets the palm's side through it: with the points body planner-arm's validation reaches
collided in 17.7 % (docs/measurements/tune-arm-points-clearance.json), always with the palm, and
in a diagnostic run on those reaches (not kept) the planned joint path itself met the obstacle in
60 of the 61 collided ones: the plan, not its execution.

The template puts the body's sizes on the learned points, and nothing else:
  upper arm   spheres of ``LINK_RADII_M[0]`` on the shoulder - elbow points (the chain's own points)
  forearm     spheres of ``LINK_RADII_M[1]`` on the elbow - wrist points, the wrist included
  palm        a 5 x 5 grid of spheres of the palm's half thickness on its mid-plane, which fill the
              palm box: the box's centre ``PALM_CENTRE_M`` out from the wrist along wrist -> hand,
              its width across the plane of forearm (elbow -> wrist) and wrist -> hand
so the clearance is left to stand for the map's prediction error and the scene's margin for safety.
The palm's orientation comes from the three decoded points: the hand site sits 3 cm to the palm
side of the forearm's axis (shared/body/arm.py ``HAND_OFFSET``), so elbow, wrist and hand span
the plane the palm's width is normal to (on E8's arm model of 2026-12-20 the decoded points give
the palm's width axis within 1.4 degrees median, 4.5 p90, of the one the decoded joints have;
1.9 / 5.5 with the autoencoder's default 3000 updates: `benchmarks/measure_template_error.py`,
docs/benchmarks.md sections template_error*). No forward kinematics of the joints:
the shoulder is the one fixed point, as in the points rule, and the first upper-arm sphere sits on
it (it does not move, so an obstacle there inhibits every neuron, as it does the points rule). The
template is not a superset of the points: the hand site lies 1.1 cm beyond the palm box's end
along wrist -> hand, and the sim has no geom there either.
"""

from __future__ import annotations

import numba
import numpy as np

from reach.shared.body import arm, robot
from reach.shared.body.scene import Scene
from reach.shared.planning import body_kernels
from reach.shared.planning.inhibition import SPACING_M, link_counts

PALM_GRID = 5  # spheres per side of the palm's mid-plane grid
PALM_LAYERS = 1  # layers of them across its thickness (their radius: the half thickness / layers)


def palm_frame(elbow_wrist: np.ndarray, hand: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The palm box of each neuron from its decoded points: centre (Nc, 3), the unit axis along
    wrist -> hand (Nc, 3) and the unit axis across the palm's width (Nc, 3); chest frame, m.
    elbow_wrist (Nc, 6), hand (Nc, 3). The width axis is (wrist - elbow) x (hand - wrist),
    normalised; nan where the two are parallel (the kernel then falls back to a sphere of the
    box's half diagonal across it on each axis point)."""
    ew, h = np.asarray(elbow_wrist, np.float64), np.asarray(hand, np.float64)
    e, w = ew[:, :3], ew[:, 3:]
    u = h - w
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    y = np.cross(w - e, u)
    with np.errstate(invalid="ignore", divide="ignore"):
        y /= np.linalg.norm(y, axis=1, keepdims=True)
    return w + robot.PALM_CENTRE_M * u, u, y


def template_spheres(elbow_wrist: np.ndarray, hand: np.ndarray, spacing: float = SPACING_M,
                     grid: int = PALM_GRID, layers: int = PALM_LAYERS) -> tuple[np.ndarray, np.ndarray]:
    """The template as spheres, for tests and drawing: centres (Nc, K, 3) m and radii (K,) m, K
    = the upper arm's and forearm's points (``link_counts``, the wrist included) + grid^2 x layers
    (the palm: ``layers`` layers of ``grid`` x ``grid`` spheres of radius half thickness / layers).
    The reference the kernel is tested against (it skips the (Nc, K, 3) array). Where forearm and
    hand lie in line (palm_frame's nan width axis) the palm spheres here are nan and meet nothing;
    the kernel puts a sphere of the box's half diagonal across it on each axis point there instead (decoded
    points never fall exactly in line: the hand site is 3 cm off the forearm's axis)."""
    ew = np.asarray(elbow_wrist, np.float64)
    n0, n1, _ = link_counts(spacing)
    sh = np.broadcast_to(np.asarray(arm.ORIGINS[0], np.float64), (len(ew), 3))
    t0 = (np.arange(n0) / n0)[None, :, None]
    t1 = (np.arange(n1 + 1) / n1)[None, :, None]
    upper = sh[:, None] + t0 * (ew[:, None, :3] - sh[:, None])
    fore = ew[:, None, :3] + t1 * (ew[:, None, 3:] - ew[:, None, :3])
    c, u, y = palm_frame(ew, hand)
    nrm = np.cross(u, y)  # across the palm's thickness
    hx, hy, hz = robot.PALM_HALF_M
    rho = hx / layers
    s = np.linspace(-(hz - rho), hz - rho, grid)
    t = np.linspace(-(hy - rho), hy - rho, grid)
    o = -hx + rho * (2 * np.arange(layers) + 1)
    palm = (c[:, None, None, None] + s[None, :, None, None, None] * u[:, None, None, None]
            + t[None, None, :, None, None] * y[:, None, None, None] + o[None, None, None, :, None] * nrm[:, None, None, None])
    radii = np.r_[np.full(n0, robot.LINK_RADII_M[0]), np.full(n1 + 1, robot.LINK_RADII_M[1]),
                  np.full(grid * grid * layers, rho)]
    return np.concatenate([upper, fore, palm.reshape(len(ew), -1, 3)], axis=1), radii


@numba.njit(cache=True, nogil=True, inline="always")
def _sphere_distance(x, y, z, r, kinds, params, bounds, cap, best, near, k):
    """min(best, signed distance - r of the sphere (x, y, z, r) to each obstacle of near[:k] whose
    bounding box grown by min(cap, best) + r holds its centre): the others are farther than cap
    or best (near: the obstacles its part can come near, _near_obstacles)."""
    for j in range(k):
        o = near[j]
        lim = min(cap, best) + r  # best so far: a sphere that cannot beat it need not be measured
        if (x < bounds[o, 0] - lim or x > bounds[o, 3] + lim or y < bounds[o, 1] - lim
                or y > bounds[o, 4] + lim or z < bounds[o, 2] - lim or z > bounds[o, 5] + lim):
            continue
        v = body_kernels.signed_distance(kinds, params, o, x, y, z) - r
        if v < best:
            best = v
    return best


@numba.njit(cache=True, nogil=True, inline="always")
def _near_obstacles(x, y, z, R, bounds, cap, near):
    """How many obstacles a part of the template within R m of (x, y, z) can come within cap m of
    (its distance to the obstacle's bounding box below cap + R); their indices, in order, go to
    near[:k], and the part's spheres are measured against those alone. Called with max(min(cap,
    best), 0): the distance to a bounding box bounds the distance to the obstacle from below only
    outside the box, which every sphere of a part is for an obstacle left out (cap < 0 comes of a
    negative margin). An obstacle left out could only have given its spheres values of at least
    that, which change neither best nor the result (tests/unit/test_body_template.py compares a
    scene of many obstacles with the numpy spheres)."""
    k = 0
    for o in range(bounds.shape[0]):
        if body_kernels.bbox_gap(bounds, o, x, y, z) - R < cap:
            near[k] = o
            k += 1
    return k


@numba.njit(cache=True, nogil=True)
def template_distance(ew, hand, shoulder, counts, radii, palm, kinds, params, bounds, caps, floor, out):
    """out[i] = the smallest signed distance - radius (m) of neuron i's template spheres
    (template_spheres, in the same order, float64, the same centres to the last bits) to an
    obstacle when it is below ``caps[i]``, else inf; it stops at the first below ``floor``.

    Each part (upper arm, forearm, palm) is skipped whole when a sphere around all of it is
    farther than cap from every obstacle's bounding box: most of the map is far from a scene, and
    the spheres one by one cost most of the pass (profiled: 155-220 ms per scene on E8's arm map
    with the test per sphere alone).

    ew (Nc, 6), hand (Nc, 3) float64 chest frame m; shoulder (3,); counts (3,) int64 points per
    link (link_counts); radii (2,) upper arm, forearm; palm (6,) centre offset, half sizes x, y, z,
    grid size, layers; kinds, params, bounds as body_kernels.pack; caps (Nc,) float64 m, each neuron's cap."""
    n0, n1 = counts[0], counts[1]
    g, layers = int(palm[4]), int(palm[5])
    hx, hy, hz = palm[1], palm[2], palm[3]
    rho = hx / layers  # the spheres' radius: layers of them across the palm's thickness fill it
    # the palm's spheres lie within this of its centre, whatever the box's roll (the in-line case too)
    r_palm = np.sqrt((hz - rho) ** 2 + (hy - rho) ** 2 + (hx - rho) ** 2) + np.sqrt(hx * hx + hy * hy)
    near = np.empty(kinds.shape[0], np.int64)
    for i in range(ew.shape[0]):
        best, cap = np.inf, caps[i]
        ex, ey, ez, wx, wy, wz = ew[i, 0], ew[i, 1], ew[i, 2], ew[i, 3], ew[i, 4], ew[i, 5]
        lx, ly, lz = ex - shoulder[0], ey - shoulder[1], ez - shoulder[2]
        k = _near_obstacles(shoulder[0] + 0.5 * lx, shoulder[1] + 0.5 * ly, shoulder[2] + 0.5 * lz,
                            0.5 * np.sqrt(lx * lx + ly * ly + lz * lz) + radii[0], bounds, max(min(cap, best), 0.0),
                            near)
        if k > 0:
            for s in range(n0):
                t = s / n0
                best = _sphere_distance(shoulder[0] + t * (ex - shoulder[0]), shoulder[1] + t * (ey - shoulder[1]),
                                        shoulder[2] + t * (ez - shoulder[2]), radii[0], kinds, params, bounds,
                                        cap, best, near, k)
                if best < floor:
                    break
        lx, ly, lz = wx - ex, wy - ey, wz - ez
        k = 0 if best < floor else _near_obstacles(ex + 0.5 * lx, ey + 0.5 * ly, ez + 0.5 * lz,
                                                   0.5 * np.sqrt(lx * lx + ly * ly + lz * lz) + radii[1], bounds,
                                                   max(min(cap, best), 0.0), near)
        if k > 0:
            for s in range(n1 + 1):
                t = s / n1
                best = _sphere_distance(ex + t * (wx - ex), ey + t * (wy - ey), ez + t * (wz - ez), radii[1],
                                        kinds, params, bounds, cap, best, near, k)
                if best < floor:
                    break
        if best >= floor:
            ux, uy, uz = hand[i, 0] - wx, hand[i, 1] - wy, hand[i, 2] - wz
            nu = np.sqrt(ux * ux + uy * uy + uz * uz)
            ux, uy, uz = ux / nu, uy / nu, uz / nu
            cx, cy, cz = wx + palm[0] * ux, wy + palm[0] * uy, wz + palm[0] * uz
            k = _near_obstacles(cx, cy, cz, r_palm, bounds, max(min(cap, best), 0.0), near)
            if k > 0:
                ax, ay, az = wx - ex, wy - ey, wz - ez
                yx, yy, yz = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux
                ny = np.sqrt(yx * yx + yy * yy + yz * yz)
                if ny > 0.0:
                    yx, yy, yz = yx / ny, yy / ny, yz / ny
                # the palm's normal (across its thickness): u x y, a unit vector (y is normal to u)
                px, py, pz = uy * yz - uz * yy, uz * yx - ux * yz, ux * yy - uy * yx
                for a in range(g):
                    sa = -(hz - rho) + a * (2.0 * (hz - rho) / (g - 1))
                    if ny > 0.0:
                        for b in range(g):
                            tb = -(hy - rho) + b * (2.0 * (hy - rho) / (g - 1))
                            for c in range(layers):
                                off = -hx + rho * (2 * c + 1)
                                best = _sphere_distance(cx + sa * ux + tb * yx + off * px,
                                                        cy + sa * uy + tb * yy + off * py,
                                                        cz + sa * uz + tb * yz + off * pz, rho, kinds, params,
                                                        bounds, cap, best, near, k)
                                if best < floor:
                                    break
                            if best < floor:
                                break
                    # forearm and hand in line: the palm's width has no direction; a sphere on each axis
                    # point as large as the box's half diagonal across it covers every roll of the box
                    else:
                        best = _sphere_distance(cx + sa * ux, cy + sa * uy, cz + sa * uz, np.sqrt(hx * hx + hy * hy),
                                                kinds, params, bounds, cap, best, near, k)
                    if best < floor:
                        break
        out[i] = best if best < cap else np.inf


def template_distances(hand: np.ndarray, elbow_wrist: np.ndarray, scene: Scene, cap: float | np.ndarray,
                       floor: float | None = None, spacing: float = SPACING_M, grid: int = PALM_GRID,
                       layers: int = PALM_LAYERS) -> np.ndarray:
    """(Nc,) float64 m: per connected neuron the smallest distance of its template (template_spheres)
    to an obstacle of ``scene`` when below ``cap`` m (a float, or (Nc,): each neuron's own), else
    inf; a value below ``floor`` (None: the smallest cap) may be any below it (the pass stops
    there). So the neurons within grow m of an obstacle are ``template_distances(...) < grow`` for
    any grow in [floor, cap] (per neuron). hand (Nc, 3), elbow_wrist (Nc, 6), chest frame, m."""
    out = np.full(len(hand), np.inf)
    if not scene or len(hand) == 0:
        return out
    kinds, params, bounds = body_kernels.pack(scene)
    caps = body_kernels.caps_of(cap, len(hand))
    hx, hy, hz = robot.PALM_HALF_M
    ew, hand = np.ascontiguousarray(elbow_wrist, np.float64), np.ascontiguousarray(hand, np.float64)
    shoulder, counts = np.asarray(arm.ORIGINS[0], np.float64), link_counts(spacing)
    radii = np.asarray(robot.LINK_RADII_M, np.float64)
    palm = np.array([robot.PALM_CENTRE_M, hx, hy, hz, grid, layers], np.float64)
    floor = float(caps.min() if floor is None else floor)
    body_kernels.split_rows(len(hand), lambda lo, hi: template_distance(
        ew[lo:hi], hand[lo:hi], shoulder, counts, radii, palm, kinds, params, bounds, caps[lo:hi], floor, out[lo:hi]))
    return out


def template_mask(hand: np.ndarray, elbow_wrist: np.ndarray, connected: np.ndarray, n: int,
                  scene: Scene, clearance: float = 0.0, spacing: float = SPACING_M) -> np.ndarray:
    """(n,) bool: the neurons whose template (template_spheres) comes within scene.margin +
    clearance m of an obstacle of ``scene``. hand (Nc, 3), elbow_wrist (Nc, 6), chest frame, m;
    connected (Nc,) the neuron of each row; a neuron with no row stays free (no plan reaches it)."""
    mask = np.zeros(int(n), bool)
    grow = float(scene.margin + float(clearance)) if scene else 0.0
    d = template_distances(hand, elbow_wrist, scene, grow, spacing=spacing)
    mask[np.asarray(connected, np.int64)[d < grow]] = True
    return mask
