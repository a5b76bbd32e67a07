"""The classical pipeline, the way MoveIt plans a reach: IK for the target, OMPL's RRTConnect in
joint space with MuJoCo collision checks, path shortcutting, a time law.

``plan_rrtconnect(cfg, start_q, target, scene, seed, time_budget_s) -> ClassicalPlan``.
Units: rad, rad/s, m (chest frame), s; timings in ms.

Stages and the choices made (numbers: benchmarks/bench_ik_baseline.py and
benchmarks/bench_rrtconnect.py on this project's shared 2-core machine, so noisy):

1. IK. The oracle's damped least squares (``oracle.ik_batch``) seeded from the start, no posture
   pull: it stops at the tolerance as KDL does in MoveIt. Measured on 100 arc targets from the
   babbled starts, all reached by every solver, none outside the limits or their 2 deg margin:
   oracle without posture 4.8e-6 m median / 9.5e-5 m max hand error, 7.7 ms median / 25 ms p99;
   mink 1.3.0 (hand-site FrameTask, posture cost 1e-3, wrist frozen, configuration limits with
   the 2 deg margin, daqp) 2.0e-5 / 9.5e-5 m, 7.4 / 16 ms; the oracle with its posture pull
   (what the babbler uses) 6.1e-9 / 1.5e-5 m but 16-26 ms median. mink is no faster than the
   oracle without posture and 4x less accurate, and brings a QP stack: the oracle it is. If the
   goal configuration collides, ``BaselineConf.ik_restarts`` random seeds (from the plan's
   seed) are tried at once and the valid solution nearest to the start is kept.
2. RRTConnect (OMPL 2.0, ``ompl`` on PyPI) on RealVectorStateSpace(5) bounded by the joint
   limits; validity: ``collision.CollisionChecker`` (no arm geom within the scene's margin of an
   obstacle), motions checked at ``resolution`` of the space's extent.
3. Shortcutting: OMPL's PathSimplifier ``reduceVertices`` then ``partialShortcutPath``, repeated
   while the path gets shorter (at most ``shortcut_rounds``). Not ``simplify``: it ends with a
   B-spline smoothing that adds many vertices and is time-bounded (not reproducible).
4. Time law: ruckig (community edition), one jerk-limited rest-to-rest move per path segment,
   phase-synchronised so every joint follows the same profile: the arm moves along exactly the
   straight joint-space segments that were collision-checked. A time law that blends through
   the vertices (toppra on a spline, or ruckig through waypoints, a Pro feature) would leave
   the checked path, and a piecewise-linear path can only be followed exactly by stopping at its
   corners. Sampled every cfg.task.dt from rest to rest, |qd| <= arm.VEL_LIMITS.

Measured (benchmarks/bench_rrtconnect.py, 50 babbled-start / arc-target pairs, one 3-10 cm
sphere on the straight joint-space path; medians, p99 in brackets, ms): free space: IK 5.8
[13], solve 1.7 [9.6], simplify 0.14 [0.4], time law 0.5 [6.7], total 8.4 [54]; with the
sphere: IK 6.9 [17], solve 11.9 [75], simplify 4.8 [36], time law 0.9 [9.3], total 28.6 [103];
50/50 planned in each, and none of the 100 executions in the sim touched the sphere. With
OMPL's default resolution 0.01 the sphere's solve drops to 1.75 ms and simplify to 1.0 ms (still
no contacts in these 50, but with no guarantee for a thin obstacle). The rest-to-rest time law
makes detours slow: 4.9 s median motion duration with the sphere, 1.6 s in free space.

Determinism: OMPL's RNG is process-global; each call re-seeds it with ``seed`` before it makes
its planner and simplifier, so a plan depends only on its inputs (one plan at a time per process).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from reach.shared.babbling import oracle
from reach.shared.body import arm
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import Scene
from reach.shared.config import Config
from reach.shared.errors import BadRequest

N_J = arm.N_ACTIVE
_LIM = arm.LIMITS[:N_J]
_VEL = arm.VEL_LIMITS[:N_J]
IK_TOL = 1e-4  # m, as the babbler's


@dataclass(frozen=True)
class BaselineConf:
    """Parameters of the classical pipeline (defaults; the planner's config would carry them)."""

    ik_restarts: int = 32  # random IK seeds tried together if the start-seeded goal collides
    # Motion checks every resolution x the space's extent (7.25 rad for the 5 joints): 0.002 ->
    # 0.0145 rad, which moves a point of the arm at most ~1 cm per joint (the hand is < 0.7 m
    # from the shoulder); OMPL's default 0.01 would step 7 cm, more than the 1 cm clearance.
    resolution: float = 0.002
    planner_range: float = 0.0  # RRTConnect step (rad); 0: OMPL's default (0.2 x the extent)
    shortcut_rounds: int = 5
    # Time law: acceleration (rad/s^2) and jerk (rad/s^3) per joint as multiples of its
    # velocity limit (chosen: full speed in ~0.5 s, full acceleration in 0.2 s; trackable by the
    # sim's servos).
    vel_scale: float = 1.0
    acc_per_vel: float = 2.0
    jerk_per_vel: float = 10.0


DEFAULTS = BaselineConf()


@dataclass(frozen=True, kw_only=True)
class ClassicalPlan:
    """Result of the pipeline. ok False: reason says which stage failed, commands is (0, 10).

    goal_q (5,) rad (NaN if IK failed); path_q (L, 5) rad, the shortcut path from start to goal;
    commands (T, 10) [q, qd] every cfg.task.dt, at rest at both ends; timing_ms per stage
    {ik, solve, simplify, time_law, total}; raw_vertices: the RRTConnect path's vertex count;
    checks: validity checks made; duration_s: (T - 1) dt.
    """

    ok: bool
    reason: str
    goal_q: np.ndarray
    path_q: np.ndarray
    commands: np.ndarray
    timing_ms: dict[str, float] = field(default_factory=dict)
    raw_vertices: int = 0
    checks: int = 0
    duration_s: float = 0.0


def _vec(x: object, n: int, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise BadRequest(f"{name}: must be {n} numbers", field=name) from None
    if a.shape != (n,) or not np.isfinite(a).all():
        raise BadRequest(f"{name}: must be {n} finite numbers, got shape {a.shape}", field=name)
    return a


# ----------------------------------------------------------------------------- stages

def goal_configuration(checker: CollisionChecker, start_q: np.ndarray, target: np.ndarray, seed: int,
                       restarts: int) -> tuple[np.ndarray | None, str]:
    """IK of target (3,) m: seeded from start_q (5,) rad, then from random seeds; the first valid
    (collision-free) solution from the start seed, else the valid one nearest to start_q.
    Returns (q (5,) or None, reason)."""
    q, err = oracle.ik_batch(target[None], start_q[None], posture=None, tol=IK_TOL)
    if err[0] < IK_TOL and checker.is_valid(q[0]):
        return q[0], ""
    rng = np.random.default_rng([seed, 1])
    seeds = rng.uniform(oracle.LO, oracle.HI, size=(restarts, N_J))
    qs, errs = oracle.ik_batch(np.broadcast_to(target, (restarts, 3)), seeds, posture=None, tol=IK_TOL)
    reached = errs < IK_TOL
    if not reached.any() and not err[0] < IK_TOL:
        return None, f"unreachable: IK leaves the hand {min(err[0], errs.min()):.4f} m from the target"
    valid = [k for k in np.flatnonzero(reached) if checker.is_valid(qs[k])]
    if not valid:
        return None, "goal_in_collision: every IK solution found puts the arm within the margin of an obstacle"
    best = min(valid, key=lambda k: float(np.abs(qs[k] - start_q).sum()))
    return qs[best], ""


def _ompl():
    from ompl import base as ob, geometric as og, util as ou  # lazy: only the baselines need OMPL

    if ou.getLogLevel().value < ou.LOG_WARN.value:  # OMPL informs about every solve by default
        ou.setLogLevel(ou.LOG_WARN)
    return ob, og, ou


def rrtconnect_path(checker: CollisionChecker, start_q: np.ndarray, goal_q: np.ndarray, seed: int,
                    time_budget_s: float, conf: BaselineConf) -> tuple[np.ndarray | None, np.ndarray | None,
                                                                       float, float]:
    """RRTConnect from start_q to goal_q (5,) rad, then shortcutting. Returns (raw path (L0, 5)
    or None, shortcut path (L, 5) or None, solve ms, simplify ms)."""
    ob, og, ou = _ompl()
    # Re-seed the process-global RNG before any sampler or simplifier of this plan exists: the
    # seeds OMPL hands to each new RNG follow from it. setSeed logs an error once RNGs exist,
    # which is the case we rely on, so it is silenced.
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)  # OMPL takes a seed > 0
    ou.setLogLevel(level)
    space = ob.RealVectorStateSpace(N_J)
    bounds = ob.RealVectorBounds(N_J)
    for j in range(N_J):
        bounds.setLow(j, float(_LIM[j, 0]))
        bounds.setHigh(j, float(_LIM[j, 1]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    q = np.empty(N_J)

    def valid(s) -> bool:
        for j in range(N_J):
            q[j] = s[j]
        return bool(checker.is_valid(q))  # a numpy bool would not cast back to C++

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(conf.resolution)
    start, goal = space.allocState(), space.allocState()
    for j in range(N_J):
        start[j], goal[j] = float(start_q[j]), float(goal_q[j])
    ss.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    if conf.planner_range > 0:
        planner.setRange(conf.planner_range)
    ss.setPlanner(planner)
    ss.setup()
    t = time.perf_counter()
    ss.solve(float(time_budget_s))
    solve_ms = (time.perf_counter() - t) * 1e3
    if not ss.haveExactSolutionPath():
        return None, None, solve_ms, 0.0
    path = ss.getSolutionPath()

    def as_array() -> np.ndarray:
        return np.array([[s[j] for j in range(N_J)] for s in path.getStates()])

    raw = as_array()
    t = time.perf_counter()
    simplifier = og.PathSimplifier(si)
    length = path.length()
    for _ in range(conf.shortcut_rounds):
        simplifier.reduceVertices(path)
        simplifier.partialShortcutPath(path)
        new = path.length()
        if new >= length - 1e-9:
            break
        length = new
    simplify_ms = (time.perf_counter() - t) * 1e3
    return raw, as_array(), solve_ms, simplify_ms


def time_law(path_q: np.ndarray, dt: float, conf: BaselineConf) -> np.ndarray:
    """Commands (T, 10) [q, qd] every dt s through the vertices of path_q (L, 5) rad: ruckig
    rest-to-rest, phase-synchronised moves along each segment; at rest at both ends."""
    import ruckig  # lazy: only the baselines need it

    vmax = conf.vel_scale * _VEL
    otg = ruckig.Ruckig(N_J)
    moves = []
    for a, b in zip(path_q[:-1], path_q[1:]):
        if np.array_equal(a, b):
            continue
        inp = ruckig.InputParameter(N_J)
        inp.current_position, inp.target_position = a.tolist(), b.tolist()
        inp.current_velocity = inp.current_acceleration = [0.0] * N_J
        inp.target_velocity = inp.target_acceleration = [0.0] * N_J
        inp.max_velocity = vmax.tolist()
        inp.max_acceleration = (conf.acc_per_vel * vmax).tolist()
        inp.max_jerk = (conf.jerk_per_vel * vmax).tolist()
        inp.synchronization = ruckig.Synchronization.Phase
        traj = ruckig.Trajectory(N_J)
        res = otg.calculate(inp, traj)
        if res not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig failed on a segment: {res}")
        moves.append(traj)
    ends = np.cumsum([0.0] + [m.duration for m in moves])
    n = int(np.ceil(ends[-1] / dt - 1e-9)) + 1
    out = np.empty((max(n, 2), 2 * N_J))
    out[:, :N_J], out[:, N_J:] = path_q[-1], 0.0  # after the last move: at rest at the goal
    out[0, :N_J] = path_q[0]
    seg = 0
    for k in range(1, n):
        t = k * dt
        while seg < len(moves) and t > ends[seg + 1]:
            seg += 1
        if seg == len(moves):
            break
        p, v, _ = moves[seg].at_time(t - ends[seg])
        out[k, :N_J], out[k, N_J:] = p, v
    # at_time can overshoot the limits by round-off at a segment's end; the vertices are inside
    out[:, :N_J] = np.clip(out[:, :N_J], _LIM[:, 0], _LIM[:, 1])
    out[:, N_J:] = np.clip(out[:, N_J:], -vmax, vmax)
    return out


# ----------------------------------------------------------------------------- the pipeline

def plan_rrtconnect(cfg: Config, start_q: np.ndarray, target: np.ndarray, scene: Scene | None, seed: int,
                    time_budget_s: float = 1.0, conf: BaselineConf = DEFAULTS,
                    checker: CollisionChecker | None = None) -> ClassicalPlan:
    """Plan a collision-free reach from start_q (5,) rad to the hand target (3,) m in scene.

    Raises BadRequest for bad input: start_q or target not finite of the right shape (field
    ``start``, ``target``), start_q outside the joint limits, or the target inside an obstacle
    (grown by the scene's margin; field ``obstacles``). A plan that fails (unreachable target,
    goal or start in collision, no path within time_budget_s) returns ok False with its reason.
    ``checker``: a CollisionChecker of this scene to reuse (its compile costs ~20 ms).
    """
    t_all = time.perf_counter()
    scene = scene if scene is not None else Scene()
    start_q = _vec(start_q, N_J, "start")
    target = _vec(target, 3, "target")
    if ((start_q < _LIM[:, 0] - 1e-9) | (start_q > _LIM[:, 1] + 1e-9)).any():
        raise BadRequest("start: outside the joint limits", field="start")
    hit = scene.which(target)
    if hit is not None:
        raise BadRequest(f"obstacles[{hit}]: the target {np.round(target, 4).tolist()} is inside it "
                         f"(grown by the {scene.margin} m margin)", field="obstacles")
    if checker is None or checker.scene != scene:
        checker = CollisionChecker(cfg.robot, scene)
    checks0 = checker.checks
    timing = dict(ik=0.0, solve=0.0, simplify=0.0, time_law=0.0, total=0.0)
    nan_q = np.full(N_J, np.nan)

    def fail(reason: str, goal_q: np.ndarray = nan_q, raw: int = 0) -> ClassicalPlan:
        timing["total"] = (time.perf_counter() - t_all) * 1e3
        return ClassicalPlan(ok=False, reason=reason, goal_q=goal_q, path_q=np.zeros((0, N_J)),
                             commands=np.zeros((0, 2 * N_J)), timing_ms=timing, raw_vertices=raw,
                             checks=checker.checks - checks0)

    if not checker.is_valid(start_q):
        return fail("start_in_collision: the arm at the start is within the margin of an obstacle "
                    f"({', '.join(checker.touching_links(start_q))})")
    t = time.perf_counter()
    goal_q, why = goal_configuration(checker, start_q, target, seed, conf.ik_restarts)
    timing["ik"] = (time.perf_counter() - t) * 1e3
    if goal_q is None:
        return fail(why)
    raw, path_q, timing["solve"], timing["simplify"] = rrtconnect_path(checker, start_q, goal_q, seed,
                                                                       time_budget_s, conf)
    if path_q is None:
        return fail(f"no_path: RRTConnect found none in {time_budget_s} s", goal_q)
    t = time.perf_counter()
    cmd = time_law(path_q, cfg.task.dt, conf)
    timing["time_law"] = (time.perf_counter() - t) * 1e3
    timing["total"] = (time.perf_counter() - t_all) * 1e3
    return ClassicalPlan(ok=True, reason="", goal_q=goal_q, path_q=path_q, commands=cmd, timing_ms=timing,
                         raw_vertices=len(raw), checks=checker.checks - checks0,
                         duration_s=(len(cmd) - 1) * cfg.task.dt)
