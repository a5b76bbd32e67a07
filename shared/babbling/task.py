"""The babbling geometry (paper Fig. 6b): the arc, its start poses, goals.

Goals lie on a horizontal circular arc of ``arc_radius`` around ``arc_centre`` in the chest frame
(x forward, y left, z up), at angles ``arc_deg_min``..``arc_deg_max`` measured from +x towards
+y. Every function takes either the whole ``Config`` or its ``TaskConf``.
Units: metres, radians; arc angles in degrees (``*deg*``).
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import arm
from reach.shared.babbling import oracle
from reach.shared.config import Config, TaskConf

N_J = arm.N_ACTIVE
# Start-pose IK: the posture it prefers ("outstretched arm", paper VI): elbow nearly straight,
# the rest at the middle of the joint ranges would be arbitrary, so the shoulder is pitched
# forward towards the arc and no roll is asked for; the elbow term dominates in the null space.
OUTSTRETCHED = np.deg2rad(np.array([45.0, 0.0, 0.0, 5.0, 0.0]))
# Seed of the start-pose IK: the arm reaching forward with a bent elbow (the forward branch).
_START_SEED = np.deg2rad(np.array([40.0, 0.0, 0.0, 60.0, 0.0]))


def _task(cfg: Config | TaskConf) -> TaskConf:
    return cfg.task if isinstance(cfg, Config) else cfg


def arc_points(cfg: Config | TaskConf, degs: np.ndarray) -> np.ndarray:
    """Points (n, 3) m on the arc's circle at the angles degs (n,) in degrees (not clamped)."""
    t = _task(cfg)
    a = np.deg2rad(np.asarray(degs, dtype=float))
    c = np.asarray(t.arc_centre, dtype=float)
    return c + t.arc_radius * np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)


def arc_point(cfg: Config | TaskConf, deg: float) -> np.ndarray:
    """One point (3,) m on the arc at the angle deg (degrees)."""
    return arc_points(cfg, np.array([deg]))[0]


def arc_deg_of(cfg: Config | TaskConf, p: np.ndarray) -> np.ndarray:
    """Arc angle (...) in degrees of points p (..., 3): the angle of their horizontal projection
    about the centre, from +x towards +y, in (-180, 180]."""
    d = np.asarray(p, dtype=float) - np.asarray(_task(cfg).arc_centre, dtype=float)
    return np.rad2deg(np.arctan2(d[..., 1], d[..., 0]))


def distance_to_arc(cfg: Config | TaskConf, p: np.ndarray) -> np.ndarray:
    """Euclidean distance (...) m from points p (..., 3) to the arc segment (ends included).

    Inside the angular range the nearest point lies at the point's own angle; outside it the
    nearest point is one of the two ends (the distance to a circle point grows with the angle
    between them, and the arc spans less than 360 degrees).
    """
    t = _task(cfg)
    p = np.asarray(p, dtype=float)
    d = p - np.asarray(t.arc_centre, dtype=float)
    rho = np.hypot(d[..., 0], d[..., 1])
    on_circle = np.hypot(rho - t.arc_radius, d[..., 2])
    deg = arc_deg_of(t, p)
    inside = (deg >= t.arc_deg_min) & (deg <= t.arc_deg_max)
    ends = arc_points(t, np.array([t.arc_deg_min, t.arc_deg_max]))  # (2, 3)
    to_ends = np.linalg.norm(p[..., None, :] - ends, axis=-1).min(axis=-1)
    return np.where(inside, on_circle, to_ends)


def start_degs(cfg: Config | TaskConf, n_starts: int) -> np.ndarray:
    """Arc angles (n,) deg of the start poses: 1 -> the fixed start, n > 1 -> evenly spread over
    [arc_deg_min, arc_deg_max], ends included."""
    t = _task(cfg)
    if n_starts == 1:
        return np.array([t.fixed_start_deg], dtype=float)
    return np.linspace(t.arc_deg_min, t.arc_deg_max, n_starts)


def start_poses(cfg: Config | TaskConf, n_starts: int) -> np.ndarray:
    """Joint configurations (n, 5) rad of the start poses: the hand on the arc at start_degs,
    the arm as outstretched as the target allows (IK with the OUTSTRETCHED posture).

    Deterministic. Raises oracle.Unreachable if a start point cannot be reached. Always on the
    Meka's own forearm (robot.forearm_scale is not read): the starts are postures, so a grown arm
    (E10) is put in the same joint poses and its hand rests a little off the arc.
    """
    pts = arc_points(cfg, start_degs(cfg, n_starts))
    return np.stack([oracle.ik(p, _START_SEED, posture=OUTSTRETCHED, max_iter=1000) for p in pts])


def sample_goal_degs(rng: np.random.Generator, cfg: Config | TaskConf, n: int) -> np.ndarray:
    """n arc angles (n,) deg drawn uniformly on [arc_deg_min, arc_deg_max]."""
    t = _task(cfg)
    return rng.uniform(t.arc_deg_min, t.arc_deg_max, size=n)


def sample_goals(rng: np.random.Generator, cfg: Config | TaskConf, n: int) -> np.ndarray:
    """n goal points (n, 3) m drawn uniformly (in angle) on the arc."""
    return arc_points(cfg, sample_goal_degs(rng, cfg, n))


def describe(cfg: Config | TaskConf) -> dict:
    """The task geometry as plain data (for `reach config --json`): arc, start angles and poses."""
    t = _task(cfg)
    out = dict(frame="chest: x forward, y left, z up (m)", arc_centre=list(t.arc_centre), arc_radius=t.arc_radius,
               arc_deg=[t.arc_deg_min, t.arc_deg_max], on_arc_tol_m=t.on_arc_tol_m)
    for n in (1, t.n_starts):
        degs = start_degs(cfg, n)
        out[f"starts_{n}"] = dict(deg=[float(d) for d in degs], hand=arc_points(cfg, degs).round(4).tolist(),
                                  joints_rad=start_poses(cfg, n).round(4).tolist())
    return out
