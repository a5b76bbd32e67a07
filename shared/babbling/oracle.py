"""The oracle: inverse kinematics and smooth joint trajectories (our stand-in for MoveIt).

The babbler uses ``babble_plan`` (a minimum-jerk reach with a random mid-course variation) to
generate training trajectories; the evaluator uses ``oracle_plan`` (the same without variation)
as its upper-bound baseline.

Units: metres, radians, seconds. Joint vectors have the 5 active joints J0..J4.
Trajectory samples lie at t = k dt, k = 0..n-1, n = round(duration / dt) + 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.body import arm, kinematics
from reach.shared.body.min_jerk import profile as min_jerk_profile
from reach.shared.errors import BadRequest

N_J = arm.N_ACTIVE
# IK solutions (and trajectories) keep this margin from the joint limits.
LIMIT_MARGIN = np.deg2rad(2.0)
LO = arm.LIMITS[:N_J, 0] + LIMIT_MARGIN
HI = arm.LIMITS[:N_J, 1] - LIMIT_MARGIN
VEL = arm.VEL_LIMITS[:N_J]

# Damped least squares: damping (m), the largest joint step per iteration (rad), the gain of the
# null-space pull towards the posture (per iteration).
_DAMPING = 0.01
_MAX_STEP = 0.2
_POSTURE_GAIN = 0.5
_PROJ_DAMPING = 1e-4
# With a posture, iterate on after reaching tol until the null-space motion is this small (rad).
_POSTURE_STILL = 1e-5
# Fine grid (points per unit of normalised time) for the peak-speed search of duration_for.
_SPEED_GRID = 1001


class Unreachable(BadRequest):
    """IK could not bring the hand within tol of the target; ``distance`` is what remained (m).

    Not planning's ``goals.Unreachable`` (code ``unreachable``: the learned map does not cover a
    target): this is the arm itself not getting there, hence a code of its own.
    """

    code = "ik_unreachable"

    def __init__(self, target: np.ndarray, distance: float, tol: float):
        self.target = np.asarray(target, dtype=float)
        self.distance = float(distance)
        super().__init__(f"target {np.round(self.target, 4).tolist()} unreachable: the hand stays "
                         f"{self.distance:.4f} m from it (tol {tol:g} m)")


# --------------------------------------------------------------------------------------------- IK
def ik_batch(targets: np.ndarray, q_seeds: np.ndarray, posture: np.ndarray | None = None,
             tol: float = 1e-4, max_iter: int = 200, forearm_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised damped-least-squares IK; never raises. ``forearm_scale``: the body's
    (robot.forearm_scale; the callers that take a cfg pass its value, so a grown arm babbles to
    goals it really reaches).

    targets (n, 3) m; q_seeds (n, 5) or (5,) rad; posture (n, 5), (5,) or None rad: a null-space
    pull towards it (the solution nearest the posture among those that reach the target).
    Returns q (n, 5) rad, inside the limits by LIMIT_MARGIN, and the remaining hand error (n,) m.
    """
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    n = len(targets)
    q = np.clip(np.broadcast_to(np.asarray(q_seeds, dtype=float), (n, N_J)), LO, HI).copy()
    post = None if posture is None else np.broadcast_to(np.asarray(posture, dtype=float), (n, N_J))
    err = np.full(n, np.inf)
    active = np.arange(n)  # rows still iterating
    eye3 = np.eye(3)
    for it in range(max_iter + 1):
        hand, J = kinematics.fk_and_jacobian(q[active], forearm_scale)
        e = targets[active] - hand
        err[active] = np.linalg.norm(e, axis=-1)
        reached = err[active] < tol
        if post is None:
            keep = ~reached
            active, e, J, reached = active[keep], e[keep], J[keep], reached[keep]
        if active.size == 0:
            break
        if it == max_iter:
            break
        qa = q[active]
        # A joint at a limit that the error would push further out is taken out of the step
        # (its column zeroed), so that the others do the work instead of stalling on the clamp.
        grad = np.einsum("nij,ni->nj", J, e)
        locked = ((qa <= LO + 1e-9) & (grad < 0)) | ((qa >= HI - 1e-9) & (grad > 0))
        Jw = J * ~locked[:, None, :]
        A = Jw @ np.swapaxes(Jw, -1, -2) + _DAMPING**2 * eye3
        Jpinv = np.swapaxes(Jw, -1, -2) @ np.linalg.inv(A)  # (m, 5, 3) damped pseudo-inverse
        dq = np.einsum("njk,nk->nj", Jpinv, e)
        if post is not None:
            # The projector uses a nearly undamped pseudo-inverse: with the DLS one the posture
            # pull leaks into the task space and leaves a steady hand error above tol.
            # I - J+ J stays bounded (eigenvalues in [0, 1]) however small the damping.
            Ap = Jw @ np.swapaxes(Jw, -1, -2) + _PROJ_DAMPING**2 * eye3
            Jp = np.swapaxes(Jw, -1, -2) @ np.linalg.inv(Ap)
            z = _POSTURE_GAIN * (post[active] - qa) * ~locked
            null = z - np.einsum("njk,nk->nj", Jp, np.einsum("nkj,nj->nk", Jw, z))
            dq = dq + null
            # rows that reached tol and barely move in the null space are done
            done = reached & (np.abs(null).max(axis=-1) < _POSTURE_STILL)
            if done.any():
                keep = ~done
                active, qa, dq = active[keep], qa[keep], dq[keep]
                if active.size == 0:
                    break
        # cap the step: DLS far from the target can ask for large joint jumps
        big = np.abs(dq).max(axis=-1, keepdims=True)
        dq = dq * np.minimum(1.0, _MAX_STEP / np.maximum(big, 1e-12))
        q[active] = np.clip(qa + dq, LO, HI)
    if active.size:
        err[active] = np.linalg.norm(targets[active] - kinematics.fk_hand(q[active], forearm_scale), axis=-1)
    return q, err


def ik(target: np.ndarray, q_seed: np.ndarray, posture: np.ndarray | None = None,
       tol: float = 1e-4, max_iter: int = 200, forearm_scale: float = 1.0) -> np.ndarray:
    """IK for one hand target (3,) m from q_seed (5,) rad; returns q (5,) rad within the limits.

    posture (5,) rad or None: a null-space pull towards that configuration. Seeding from the
    current pose keeps the solution on the nearby branch. Raises Unreachable (a ValueError) with
    the remaining distance if the hand cannot get within tol (m).
    """
    q, err = ik_batch(np.asarray(target, dtype=float)[None], np.asarray(q_seed, dtype=float)[None],
                      None if posture is None else np.asarray(posture, dtype=float)[None],
                      tol=tol, max_iter=max_iter, forearm_scale=forearm_scale)
    if not err[0] < tol:
        raise Unreachable(target, err[0], tol)
    return q[0]


# ----------------------------------------------------------------------------------- trajectories
def _n_samples(duration: float, dt: float) -> int:
    return int(round(duration / dt)) + 1


def _tau(duration: float, dt: float) -> np.ndarray:
    """Normalised time (n,) in [0, 1] of the samples k dt."""
    return np.clip(np.arange(_n_samples(duration, dt)) * dt / duration, 0.0, 1.0)


def bump(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """b(tau) = 64 tau^3 (1 - tau)^3 on [0, 1] (0 outside), peak 1 at 0.5, and db/dtau.

    b, b' and b'' vanish at both ends, so adding it keeps a trajectory's ends and their
    velocities and accelerations.
    """
    inside = (tau > 0.0) & (tau < 1.0)
    t = np.where(inside, tau, 0.0)
    b = np.where(inside, 64.0 * t**3 * (1.0 - t) ** 3, 0.0)
    db = np.where(inside, 192.0 * t**2 * (1.0 - t) ** 2 * (1.0 - 2.0 * t), 0.0)
    return b, db


def bumps(tau: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """m bumps spread in time, (len(tau), m) values and d/dtau.

    Bump j covers [j, j + 2] / (m + 1) (neighbours overlap by half, together they cover [0, 1]);
    m = 1 is the single bump over the whole reach.
    """
    w = 2.0 / (m + 1)
    starts = np.arange(m) / (m + 1)
    u = (np.asarray(tau)[:, None] - starts[None, :]) / w
    b, db = bump(u)
    return b, db / w


def min_jerk(q0: np.ndarray, q1: np.ndarray, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk joint trajectory: q (n, 5) rad and analytic qd (n, 5) rad/s at t = k dt."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    s, ds = min_jerk_profile(_tau(duration, dt))
    d = q1 - q0
    return q0 + s[:, None] * d, (ds / duration)[:, None] * d


def _as_vias(via: np.ndarray) -> np.ndarray:
    """Via offsets as (m, 5): a single (5,) vector is one bump."""
    v = np.asarray(via, dtype=float)
    return v[None] if v.ndim == 1 else v


def _bounds(q0: np.ndarray, q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[LO, HI], widened to include q0 and q1 (a start given outside the margin, e.g. q = 0 with
    the elbow at its limit, must not be pulled in by a jump)."""
    return np.minimum(LO, np.minimum(q0, q1)), np.maximum(HI, np.maximum(q0, q1))


def fit_via(q0: np.ndarray, q1: np.ndarray, via: np.ndarray) -> np.ndarray:
    """Shrink each joint's via offsets (m, 5) just enough that the path stays within [LO, HI].

    The straight min-jerk part stays between q0 and q1; only the bumps can leave the limits, and
    scaling a joint's offsets keeps its path smooth (a plain clip would put corners in it).
    """
    q0, q1, v = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float), _as_vias(via)
    tau = np.linspace(0.0, 1.0, _SPEED_GRID)
    s, _ = min_jerk_profile(tau)
    b, _ = bumps(tau, len(v))
    lin = q0 + s[:, None] * (q1 - q0)  # (g, 5)
    B = b @ v  # (g, 5) unscaled bump displacement
    lo, hi = _bounds(q0, q1)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(B > 0, (hi - lin) / B, np.where(B < 0, (lo - lin) / B, np.inf))
    scale = np.clip(np.min(room, axis=0), 0.0, 1.0)
    return v * scale


def via_trajectory(q0: np.ndarray, q1: np.ndarray, via: np.ndarray, duration: float,
                   dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Start-to-goal trajectory with mid-course variation: q (n, 5) rad, analytic qd (n, 5) rad/s.

    q(tau) = q0 + (q1 - q0) s(tau) + sum_j via_j b_j(tau), tau = t / duration; via is (5,) (one
    bump) or (m, 5) (m bumps spread in time). The offsets are first shrunk per joint (fit_via) so
    that the path stays inside the limits; any sample still outside (between grid points) is
    clipped, with its velocity set to 0.
    """
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    v = fit_via(q0, q1, via)
    tau = _tau(duration, dt)
    s, ds = min_jerk_profile(tau)
    b, db = bumps(tau, len(v))
    q = q0 + s[:, None] * (q1 - q0) + b @ v
    qd = (ds[:, None] * (q1 - q0) + db @ v) / duration
    lo, hi = _bounds(q0, q1)
    out = (q < lo) | (q > hi)
    return np.clip(q, lo, hi), np.where(out, 0.0, qd)


def peak_speed_unit(q0: np.ndarray, q1: np.ndarray, via: np.ndarray | None = None) -> np.ndarray:
    """Peak |dq/dtau| (5,) rad per unit normalised time; the peak speed at duration T is this / T."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    tau = np.linspace(0.0, 1.0, _SPEED_GRID)
    _, ds = min_jerk_profile(tau)
    v = np.zeros((1, N_J)) if via is None else fit_via(q0, q1, via)
    _, db = bumps(tau, len(v))
    return np.abs(ds[:, None] * (q1 - q0) + db @ v).max(axis=0)


def duration_for(q0: np.ndarray, q1: np.ndarray, via: np.ndarray | None, cfg) -> float:
    """Shortest duration (s) >= cfg.task.min_duration_s, a multiple of cfg.task.dt, whose peak
    joint speeds stay within arm.VEL_LIMITS[:5] (peak found on a fine grid; via may be None)."""
    dt = cfg.task.dt
    need = float(np.max(peak_speed_unit(q0, q1, via) / VEL))
    # the 1e-9 keeps an exact multiple of dt from being rounded up by float noise
    k = max(int(np.ceil(cfg.task.min_duration_s / dt - 1e-9)), int(np.ceil(need / dt - 1e-9)))
    return k * dt


# ---------------------------------------------------------------------------------------- plans
@dataclass
class OraclePlan:
    """One reach: commands cmd (T, 10) = [q (rad), qd (rad/s)] at t = k dt, the goal's joint
    configuration q_goal (5,) rad, the hand goal (3,) m (chest frame), the duration (s), the start
    q_start (5,) rad and the via offsets actually used, (m, 5) rad (zeros for the oracle)."""

    cmd: np.ndarray
    q_goal: np.ndarray
    goal: np.ndarray
    duration: float
    q_start: np.ndarray
    via: np.ndarray

    @property
    def q(self) -> np.ndarray:
        return self.cmd[:, :N_J]

    @property
    def qd(self) -> np.ndarray:
        return self.cmd[:, N_J:]


def goal_configuration(q_start: np.ndarray, goal: np.ndarray, forearm_scale: float = 1.0) -> np.ndarray:
    """IK of the goal seeded from q_start with a pull towards q_start: the solution of the nearby
    branch that moves the joints least (a null-space choice, the hand still reaches goal)."""
    q_start = np.asarray(q_start, dtype=float)
    return ik(goal, q_start, posture=q_start, forearm_scale=forearm_scale)


def plan_through(cfg, q_start: np.ndarray, goal: np.ndarray, q_goal: np.ndarray, via: np.ndarray) -> OraclePlan:
    """The oracle's trajectory from q_start (5,) rad to the IK solution q_goal (5,) of goal (3,) m
    through the via-point offsets via (k, 5) rad (zeros: a plain minimum-jerk reach), sampled
    every cfg.task.dt within the velocity limits."""
    via = fit_via(q_start, q_goal, via)
    duration = duration_for(q_start, q_goal, via, cfg)
    q, qd = via_trajectory(q_start, q_goal, via, duration, cfg.task.dt)
    return OraclePlan(cmd=np.concatenate([q, qd], axis=1), q_goal=q_goal,
                      goal=np.asarray(goal, dtype=float).copy(), duration=duration,
                      q_start=np.asarray(q_start, dtype=float).copy(), via=via)


def draw_via(rng: np.random.Generator, cfg) -> np.ndarray:
    """Random via offsets (cfg.babble.via_points, 5) rad, N(0, cfg.babble.via_sigma) per joint."""
    return rng.normal(0.0, cfg.babble.via_sigma, size=(max(cfg.babble.via_points, 1), N_J)) \
        * (cfg.babble.via_points > 0)


def babble_plan(rng: np.random.Generator, cfg, q_start: np.ndarray, goal: np.ndarray) -> OraclePlan:
    """A babbling reach from q_start (5,) rad to the hand goal (3,) m with random variation.

    Draws only the via offsets from rng (so the same rng state gives the same plan). Raises
    Unreachable if the goal has no IK solution near q_start.
    """
    q_start = np.asarray(q_start, dtype=float)
    q_goal = goal_configuration(q_start, goal, cfg.robot.forearm_scale)
    return plan_through(cfg, q_start, goal, q_goal, draw_via(rng, cfg))


def oracle_plan(cfg, q_start: np.ndarray, goal: np.ndarray) -> OraclePlan:
    """The baseline: the minimum-jerk reach from q_start (5,) rad to the goal (3,) m, no variation."""
    q_start = np.asarray(q_start, dtype=float)
    q_goal = goal_configuration(q_start, goal, cfg.robot.forearm_scale)
    return plan_through(cfg, q_start, goal, q_goal, np.zeros((1, N_J)))


def babble_plans(rng: np.random.Generator, cfg, q_starts: np.ndarray,
                 goals: np.ndarray) -> list[OraclePlan | None]:
    """Many babble_plan at once (vectorised IK): q_starts (n, 5) or (5,), goals (n, 3).

    Same rng stream as n calls of babble_plan in order (every plan draws its via offsets, even
    one whose goal is unreachable); an unreachable goal gives None in its place.
    """
    goals = np.atleast_2d(np.asarray(goals, dtype=float))
    q_starts = np.broadcast_to(np.asarray(q_starts, dtype=float), (len(goals), N_J))
    q_goals, err = ik_batch(goals, q_starts, posture=q_starts, forearm_scale=cfg.robot.forearm_scale)
    out: list[OraclePlan | None] = []
    for i in range(len(goals)):
        via = draw_via(rng, cfg)
        out.append(plan_through(cfg, q_starts[i], goals[i], q_goals[i], via) if err[i] < 1e-4 else None)
    return out
