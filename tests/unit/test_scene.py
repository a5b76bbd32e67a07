"""Scenes (shared/body/scene.py, scene_file.py), obstacles in the sim (robot.py, sim.py) and the
collision checker (collision.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reach.shared.body import kinematics, robot
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import (MAX_OBSTACLES, Box, Capsule, Scene, Sphere, scene_from_dict,
                                     scene_from_obstacles)
from reach.shared.body.scene_file import scene_from_toml
from reach.shared.body.sim import CommandError, Sim
from reach.shared.config import Config, RobotConf
from reach.shared.errors import BadRequest

Q_A = np.array([0.3, -0.3, 0.2, 0.8, 0.3])
Q_B = np.array([0.9, -0.6, -0.2, 1.4, 0.6])
BOX = {"box": {"centre": [0.4, 0.2, 0.1], "half_size": [0.03, 0.04, 0.05]}}
SPHERE = {"sphere": {"centre": [0.4, 0.0, 0.0], "radius": 0.05}}
CAPSULE = {"capsule": {"from": [0.3, 0.0, 0.0], "to": [0.3, 0.0, 0.2], "radius": 0.02}}
FAR = scene_from_obstacles([{"sphere": {"centre": [1.0, -0.8, 0.5], "radius": 0.05}}])


def reach_cmd(dt: float) -> np.ndarray:
    """Minimum-jerk command (T, 10) from Q_A to Q_B in 2 s."""
    t = np.arange(0.0, 2.0 + 1e-9, dt)
    s = t / 2.0
    pos = Q_A + (Q_B - Q_A) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    vel = (Q_B - Q_A) * ((30 * s**2 - 60 * s**3 + 30 * s**4) / 2.0)[:, None]
    return np.hstack([pos, vel])


def mid_q(cfg: Config) -> np.ndarray:
    """The reach's configuration (5,) rad half way through."""
    cmd = reach_cmd(cfg.task.dt)
    return cmd[len(cmd) // 2, :5]


@pytest.fixture(scope="module")
def cfg() -> Config:
    return Config()


# ----------------------------------------------------------------------------- parsing

def test_wire_round_trip() -> None:
    s = scene_from_obstacles([BOX, SPHERE, CAPSULE], margin=0.02)
    assert s.obstacles == (Box((0.4, 0.2, 0.1), (0.03, 0.04, 0.05)), Sphere((0.4, 0.0, 0.0), 0.05),
                           Capsule((0.3, 0.0, 0.0), (0.3, 0.0, 0.2), 0.02))
    assert s.margin == 0.02
    assert scene_from_dict(s.to_dict()) == s
    assert hash(s) == hash(scene_from_dict(s.to_dict()))
    assert scene_from_obstacles(None) == scene_from_obstacles([]) == Scene()
    assert not Scene() and s


@pytest.mark.parametrize("obstacles, margin, field", [
    ([BOX, SPHERE, {"box": {"centre": [0, 0, 0], "half_size": [0.1, -0.1, 0.1]}}], 0.01, "obstacles[2].box.half_size"),
    ([{"sphere": {"centre": [0, 0, 0], "radius": 0.0}}], 0.01, "obstacles[0].sphere.radius"),
    ([SPHERE, {"sphere": {"centre": [0, float("nan"), 0], "radius": 0.1}}], 0.01, "obstacles[1].sphere.centre"),
    ([{"sphere": {"centre": [0, 0], "radius": 0.1}}], 0.01, "obstacles[0].sphere.centre"),
    ([{"sphere": {"centre": "here", "radius": 0.1}}], 0.01, "obstacles[0].sphere.centre"),
    ([{"capsule": {"from": [0, 0, 0], "radius": 0.1}}], 0.01, "obstacles[0].capsule.to"),
    ([{"capsule": {"from": [0, 0, 0], "to": [0, 0, 1], "radius": True}}], 0.01, "obstacles[0].capsule.radius"),
    ([{"box": {"centre": [0, 0, 0], "half_size": [1, 1, 1], "colour": "red"}}], 0.01, "obstacles[0].box.colour"),
    ([{"cone": {}}], 0.01, "obstacles[0]"),
    ([BOX, {"box": {}, "sphere": {}}], 0.01, "obstacles[1]"),
    ([{"box": [0, 0, 0]}], 0.01, "obstacles[0].box"),
    ([{"sphere": {"centre": [100.0, 0, 0], "radius": 0.1}}], 0.01, "obstacles[0].sphere.centre"),
    ({"box": {}}, 0.01, "obstacles"),
    ([SPHERE] * (MAX_OBSTACLES + 1), 0.01, "obstacles"),
    ([SPHERE], -0.01, "margin"),
    ([SPHERE], "1cm", "margin"),
])
def test_parse_errors_name_the_field(obstacles: object, margin: object, field: str) -> None:
    with pytest.raises(BadRequest) as e:
        scene_from_obstacles(obstacles, margin)
    assert e.value.field == field
    assert e.value.code == "bad_request"
    assert field.split(".")[0] in e.value.message


def test_scene_file() -> None:
    text = """
margin = 0.015
[[obstacles]]
box = { centre = [0.4, 0.2, 0.1], half_size = [0.03, 0.04, 0.05] }
[[obstacles]]
capsule = { from = [0.3, 0.0, 0.0], to = [0.3, 0.0, 0.2], radius = 0.02 }
"""
    s = scene_from_toml(text)
    assert s == scene_from_obstacles([BOX, CAPSULE], margin=0.015)
    with pytest.raises(BadRequest) as e:
        scene_from_toml("[[obstacles]]\nsphere = { centre = [0, 0, 0], radius = -1 }\n")
    assert e.value.field == "obstacles[0].sphere.radius"
    with pytest.raises(BadRequest) as e:
        scene_from_toml("obstacles = [")
    assert e.value.field == "scene"
    assert scene_from_toml("") == Scene()


def test_inside_and_signed_distance() -> None:
    s = scene_from_obstacles([BOX, SPHERE, CAPSULE], margin=0.01)
    pts = np.array([[0.4, 0.2, 0.1],  # box centre
                    [0.4, 0.2, 0.1 + 0.05 + 0.005],  # 5 mm above the box: inside the margin
                    [0.4, 0.2, 0.1 + 0.05 + 0.02],  # 2 cm above: outside
                    [0.4, 0.0, 0.049],  # in the sphere
                    [0.3, 0.015, 0.1],  # in the capsule
                    [0.3, 0.0, 0.24],  # 2 cm beyond the capsule's end cap (0.2 + 0.02)
                    [0.0, 0.0, 0.5]])
    np.testing.assert_array_equal(s.inside(pts), [True, True, False, True, True, False, False])
    np.testing.assert_array_equal(s.inside(pts, margin=0.0), [True, False, False, True, True, False, False])
    np.testing.assert_allclose(s.signed_distance(pts[[0, 2, 5]]), [-0.03, 0.02, 0.02], atol=1e-12)
    assert s.which(pts[4]) == 2 and s.which(pts[6]) is None
    assert not Scene().inside(pts).any()


# ----------------------------------------------------------------------------- the model

def test_mjcf_without_scene_is_the_arm_alone() -> None:
    rc = RobotConf()
    assert robot.build_mjcf(rc, None) == robot.build_mjcf(rc, Scene()) == robot.build_mjcf(rc)
    m = robot.load_model(rc)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not m.geom_contype.any() and not m.geom_conaffinity.any()


def test_scene_model_filters_contacts_to_arm_vs_obstacle() -> None:
    s = scene_from_obstacles([BOX, SPHERE, CAPSULE, {"capsule": {"from": [1, 1, 1], "to": [1, 1, 1], "radius": 0.1}}])
    m = robot.load_model(RobotConf(), s)
    assert not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert [m.geom(f"obstacle_{i}").type for i in range(4)] == [mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE,
                                                               mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE]
    np.testing.assert_allclose(m.geom("obstacle_0").size, [0.03, 0.04, 0.05])
    # the arm's geoms overlap one another at every joint: none of those pairs is a contact, and
    # the obstacles overlap (sphere and capsule): nor is that one
    d = mujoco.MjData(m)
    d.qpos[:5] = [-1.0, 0.0, 0.0, 0.0, 0.0]  # arm straight back: far from every obstacle
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    assert robot.shared_model(RobotConf(), s) is robot.shared_model(RobotConf(), s)


# ----------------------------------------------------------------------------- the sim

@pytest.fixture(scope="module")
def sweep_box(cfg: Config) -> Scene:
    """A box around the hand's position half way through the reach Q_A -> Q_B."""
    mid = kinematics.fk_hand(mid_q(cfg))
    return scene_from_obstacles([{"box": {"centre": mid.tolist(), "half_size": [0.04, 0.04, 0.04]}}])


def test_sweep_through_a_box_reports_contacts(cfg: Config, sweep_box: Scene) -> None:
    cmd = reach_cmd(cfg.task.dt)
    ex = Sim(cfg, sweep_box).execute(cmd, start=Q_A)
    assert ex.contacts > 10
    assert 0.0 < ex.first_contact_s < 1.0  # the hand reaches the box before half time
    assert ex.max_penetration_m > 0.0
    assert ex.contact_links and set(ex.contact_links) <= {
        "shoulder_pitch_link", "shoulder_roll_link", "upper_arm_roll_link", "elbow_link", "forearm_roll_link",
        "wrist_pitch_link", "wrist_yaw_link", "palm"}
    rep = ex.contact_report()
    assert rep["contacts"] == ex.contacts and rep["contact_links"] == list(ex.contact_links)
    # the box is solid: the arm is held off its path
    free = Sim(cfg).execute(cmd, start=Q_A)
    assert np.abs(ex.hand - free.hand).max() > 0.01


def test_free_space_no_contacts_same_samples(cfg: Config, sweep_box: Scene) -> None:
    cmd = reach_cmd(cfg.task.dt)
    bare = Sim(cfg).execute(cmd, start=Q_A)
    assert bare.contacts == 0 and bare.first_contact_s is None and bare.contact_links == ()
    sim = Sim(cfg, FAR)
    far = sim.execute(cmd, start=Q_A)
    assert far.contacts == 0 and far.max_penetration_m == 0.0
    np.testing.assert_array_equal(far.samples, bare.samples)  # contacts on, none made: same physics
    sim.set_scene(sweep_box)
    assert sim.execute(cmd, start=Q_A).contacts > 0
    sim.set_scene(None)
    again = sim.execute(cmd, start=Q_A)
    np.testing.assert_array_equal(again.samples, bare.samples)
    np.testing.assert_array_equal(again.final_q, bare.final_q)


def test_execute_in_is_for_that_execution_only(cfg: Config, sweep_box: Scene) -> None:
    cmd = reach_cmd(cfg.task.dt)
    sim = Sim(cfg, FAR)
    ex = sim.execute_in(sweep_box, cmd, start=Q_A)
    assert ex.contacts > 10 and sim.scene == FAR  # the box was there for the execution, FAR is back
    with pytest.raises(CommandError):  # bad input: the sim's own scene is back all the same
        sim.execute_in(sweep_box, cmd[:, :3], start=Q_A)
    assert sim.scene == FAR
    bare = Sim(cfg).execute_in(None, cmd, start=Q_A)
    np.testing.assert_array_equal(bare.samples, Sim(cfg).execute(cmd, start=Q_A).samples)


def test_set_scene_keeps_the_state(cfg: Config) -> None:
    sim = Sim(cfg)
    sim.reset(Q_B)
    before = sim.state()
    sim.set_scene(FAR)
    after = sim.state()
    np.testing.assert_array_equal(before.q, after.q)
    np.testing.assert_array_equal(before.hand, after.hand)
    with pytest.raises(TypeError):
        sim.set_scene({"obstacles": []})  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- the checker

def test_collision_checker(cfg: Config, sweep_box: Scene) -> None:
    cc = CollisionChecker(cfg.robot, sweep_box)
    cmd = reach_cmd(cfg.task.dt)
    assert cc.is_valid(Q_A) and not cc.is_valid(mid_q(cfg))
    assert "palm" in cc.touching_links(mid_q(cfg))
    rng = np.random.default_rng(0)
    qs = np.concatenate([cmd[::2, :5], Q_A + rng.normal(0, 0.3, size=(40, 5))])
    valid = cc.valid_batch(qs)
    clear = np.array([cc.clearance(q) for q in qs])
    np.testing.assert_array_equal(valid, clear >= cc.margin)
    assert CollisionChecker(cfg.robot, None).is_valid(mid_q(cfg))


def test_the_example_scene_file_parses_and_keeps_clear_of_the_readme_s_target() -> None:
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    s = scene_from_toml((root / "examples/scene.toml").read_text())
    assert len(s.obstacles) == 1 and s.margin == 0.01
    assert "--scene examples/scene.toml" in (root / "README.md").read_text()
    target = np.array([0.45, 0.35, 0.084])
    assert not s.inside(target[None], s.margin)[0]  # the README's target is outside it
    from reach.shared import config
    from reach.shared.babbling import babble
    from reach.shared.body import kinematics
    from reach.shared.body.collision import CollisionChecker
    cfg = config.load()
    q0 = babble.start_poses(cfg, 1)[0]
    hand = kinematics.fk_hand(q0)
    assert CollisionChecker(cfg.robot, s).is_valid(q0)  # the arm at the start pose is clear of it
    line = hand + np.linspace(0, 1, 50)[:, None] * (target - hand)
    assert s.inside(line, 0.0).any()  # it stands on the straight way to the target
