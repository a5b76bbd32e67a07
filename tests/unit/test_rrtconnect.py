"""The classical pipeline (shared/baselines/rrtconnect.py): IK + RRTConnect + shortcutting +
time law, in a scene with a box between a babbled start and an arc target."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared.babbling import babble, oracle, task
from reach.shared.baselines.rrtconnect import ClassicalPlan, plan_rrtconnect, time_law, DEFAULTS
from reach.shared.body import arm, kinematics
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import Scene, scene_from_obstacles
from reach.shared.body.sim import Sim, validate_command
from reach.shared.config import Config
from reach.shared.errors import BadRequest

VEL = arm.VEL_LIMITS[:5]
SEED = 1


@pytest.fixture(scope="module")
def cfg() -> Config:
    return Config()


@pytest.fixture(scope="module")
def problem(cfg: Config) -> tuple[np.ndarray, np.ndarray, Scene]:
    """A babbled start, an arc target, and a box around the hand half way along the straight
    joint-space path between them (the oracle's path goes through it)."""
    q0 = babble.start_poses(cfg, cfg.task.n_starts)[3]
    target = task.arc_point(cfg, -30.0)
    q_goal = oracle.ik(target, q0)
    mid = kinematics.fk_hand((q0 + q_goal) / 2)
    scene = scene_from_obstacles([{"box": {"centre": mid.tolist(), "half_size": [0.04, 0.04, 0.04]}}])
    return q0, target, scene


@pytest.fixture(scope="module")
def plan(cfg: Config, problem) -> ClassicalPlan:
    q0, target, scene = problem
    return plan_rrtconnect(cfg, q0, target, scene, seed=SEED, time_budget_s=2.0)


def test_the_box_is_in_the_way(cfg: Config, problem) -> None:
    q0, target, scene = problem
    ex = Sim(cfg, scene).execute(oracle.oracle_plan(cfg, q0, target).cmd, start=q0)
    assert ex.contacts > 0


def test_collision_free_path(cfg: Config, problem, plan: ClassicalPlan) -> None:
    q0, target, scene = problem
    assert plan.ok, plan.reason
    assert np.linalg.norm(kinematics.fk_hand(plan.goal_q) - target) < 1e-4
    np.testing.assert_array_equal(plan.path_q[0], q0)
    np.testing.assert_array_equal(plan.path_q[-1], plan.goal_q)
    assert plan.raw_vertices >= len(plan.path_q) >= 3  # the box forces a detour
    cc = CollisionChecker(cfg.robot, scene)
    assert cc.valid_batch(plan.commands[:, :5]).all()
    assert set(plan.timing_ms) == {"ik", "solve", "simplify", "time_law", "total"}
    assert plan.timing_ms["total"] >= plan.timing_ms["solve"] > 0.0


def test_commands_at_rest_within_limits(cfg: Config, plan: ClassicalPlan) -> None:
    cmd = plan.commands
    validate_command(cmd, cfg.task.dt)  # the sim accepts it
    np.testing.assert_array_equal(cmd[0, :5], plan.path_q[0])
    np.testing.assert_array_equal(cmd[-1, :5], plan.goal_q)
    assert not cmd[[0, -1], 5:].any()
    assert (np.abs(cmd[:, 5:]) <= VEL * (1 + 1e-9)).all()
    assert (np.abs(np.diff(cmd[:, :5], axis=0)) / cfg.task.dt <= VEL * (1 + 1e-9)).all()
    lim = arm.LIMITS[:5]
    assert ((cmd[:, :5] >= lim[:, 0]) & (cmd[:, :5] <= lim[:, 1])).all()
    assert plan.duration_s == pytest.approx((len(cmd) - 1) * cfg.task.dt)


def test_executes_without_contacts(cfg: Config, problem, plan: ClassicalPlan) -> None:
    q0, target, scene = problem
    ex = Sim(cfg, scene).execute(plan.commands, start=q0)
    assert ex.contacts == 0, (ex.contact_links, ex.max_penetration_m)
    assert np.linalg.norm(ex.final_hand - target) < 0.005


def test_deterministic_given_the_seed(cfg: Config, problem, plan: ClassicalPlan) -> None:
    q0, target, scene = problem
    free = plan_rrtconnect(cfg, q0, target, None, seed=5)  # some other plan in between
    again = plan_rrtconnect(cfg, q0, target, scene, seed=SEED, time_budget_s=2.0)
    np.testing.assert_array_equal(again.path_q, plan.path_q)
    np.testing.assert_array_equal(again.commands, plan.commands)
    assert free.ok and len(free.path_q) == 2  # free space: the straight segment


def test_target_inside_an_obstacle_is_refused(cfg: Config, problem) -> None:
    q0, target, _ = problem
    scene = scene_from_obstacles([{"sphere": {"centre": [1.0, 1.0, 1.0], "radius": 0.05}},
                                  {"sphere": {"centre": (target + [0.0, 0.0, 0.055]).tolist(), "radius": 0.05}}])
    with pytest.raises(BadRequest) as e:  # 5 mm from the surface: inside the 1 cm margin
        plan_rrtconnect(cfg, q0, target, scene, seed=SEED)
    assert e.value.field == "obstacles" and "obstacles[1]" in e.value.message


def test_bad_input(cfg: Config, problem) -> None:
    q0, target, scene = problem
    for start, field in ((q0[:4], "start"), (np.r_[q0[:4], np.nan], "start"), (np.r_[q0[:4], 3.0], "start")):
        with pytest.raises(BadRequest) as e:
            plan_rrtconnect(cfg, start, target, scene, seed=SEED)
        assert e.value.field == field
    with pytest.raises(BadRequest) as e:
        plan_rrtconnect(cfg, q0, [0.4, 0.2], scene, seed=SEED)
    assert e.value.field == "target"


def test_failures_give_a_reason(cfg: Config, problem) -> None:
    q0, target, _ = problem
    far = plan_rrtconnect(cfg, q0, [2.0, 0.0, 0.0], None, seed=SEED)
    assert not far.ok and far.reason.startswith("unreachable") and far.commands.shape == (0, 10)
    elbow = kinematics.joint_positions(q0)[kinematics.POINT_NAMES.index("elbow")]
    at_start = scene_from_obstacles([{"sphere": {"centre": elbow.tolist(), "radius": 0.03}}])  # round the elbow
    res = plan_rrtconnect(cfg, q0, target, at_start, seed=SEED)
    assert not res.ok and res.reason.startswith("start_in_collision") and "elbow_link" in res.reason


def test_time_law_follows_the_segments(cfg: Config) -> None:
    path = np.array([[0.3, -0.3, 0.2, 0.8, 0.3], [0.6, -0.3, 0.0, 1.0, 0.3], [0.9, -0.6, -0.2, 1.4, 0.6]])
    cmd = time_law(path, cfg.task.dt, DEFAULTS)
    # every sample lies on one of the two straight segments (phase-synchronised moves)
    def off(seg_a: np.ndarray, seg_b: np.ndarray, q: np.ndarray) -> np.ndarray:
        d = seg_b - seg_a
        s = np.clip((q - seg_a) @ d / (d @ d), 0.0, 1.0)
        return np.linalg.norm(q - (seg_a + s[:, None] * d), axis=1)
    q = cmd[:, :5]
    dist = np.minimum(off(path[0], path[1], q), off(path[1], path[2], q))
    assert dist.max() < 1e-9
    assert not cmd[[0, -1], 5:].any()
