"""A grown arm (robot.forearm_scale, issue 11 item 5): the MuJoCo sim, the analytic forward
kinematics and the oracle's IK all see the longer forearm."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared import config
from reach.shared.babbling import babble, oracle, task
from reach.shared.body import arm, kinematics, robot
from reach.shared.body.sim import Sim

Q = np.array([0.3, -0.4, 0.2, 1.2, 0.5])
GROWN = config.override(config.Config(), ["robot.forearm_scale=1.1"])


def test_scale_one_leaves_the_mjcf_unchanged() -> None:
    base = config.Config().robot
    assert robot.build_mjcf(base) == robot.build_mjcf(config.override(config.Config(), ["robot.forearm_scale=1.0"]).robot)
    assert robot.build_mjcf(base) != robot.build_mjcf(GROWN.robot)


def test_grown_sim_moves_the_hand_along_the_forearm_by_the_growth() -> None:
    """10 % of the 0.27747 m forearm: the wrist, and the rigidly attached hand, move 2.77 cm
    along the elbow -> wrist direction; real MuJoCo on both bodies, after an executed hold."""
    normal, grown = Sim(config.Config()), Sim(GROWN)
    h0, h1 = normal.fk(Q)[0], grown.fk(Q)[0]
    pts = kinematics.joint_positions(Q)
    forearm = pts[3] - pts[2]  # elbow -> wrist, chest frame
    shift = h1 - h0
    assert np.linalg.norm(shift) == pytest.approx(0.1 * abs(arm.ORIGINS[arm.FOREARM][2]), abs=1e-9)
    assert np.dot(shift, forearm) / (np.linalg.norm(shift) * np.linalg.norm(forearm)) == pytest.approx(1.0, abs=1e-9)
    # what the sim senses while executing (the vision features) is the grown hand too
    cmd = np.hstack([np.tile(Q, (5, 1)), np.zeros((5, 5))])
    ex0, ex1 = normal.execute(cmd, start=Q), grown.execute(cmd, start=Q)
    assert np.linalg.norm(ex1.final_hand - ex0.final_hand) == pytest.approx(0.027747, abs=2e-4)
    assert np.allclose(ex1.samples[:, :20], ex0.samples[:, :20], atol=1e-3)  # same motor and joints
    assert np.allclose(arm.head_to_chest(ex1.samples[-1, 20:]), ex1.hand[-1])


def test_analytic_fk_and_ik_follow_the_grown_body() -> None:
    q = np.array([[0.1, -0.2, 0.0, 0.9, 0.2], Q])
    assert np.allclose(kinematics.fk_hand(q, 1.1), Sim(GROWN).fk(q), atol=1e-12)
    # the babbling generator's IK on the grown body: its joint goals reach the arc on that body
    specs = babble.episode_specs(GROWN, 1, [0, 1, 2], babble.start_poses(GROWN, 8), "train")
    for s in specs:
        assert np.linalg.norm(kinematics.fk_hand(s.plan.q_goal, 1.1) - s.goal) < 1e-4
        assert np.linalg.norm(kinematics.fk_hand(s.plan.q_goal) - s.goal) > 0.01
    # the starts are postures, the same on both bodies
    assert np.array_equal(task.start_poses(GROWN, 8), task.start_poses(config.Config(), 8))
    target = kinematics.fk_hand(Q, 1.1)
    assert np.linalg.norm(kinematics.fk_hand(oracle.ik(target, Q + 0.1, forearm_scale=1.1), 1.1) - target) < 1e-4


def test_forearm_scale_is_bounded() -> None:
    with pytest.raises(config.ConfigError, match="robot.forearm_scale"):
        config.override(config.Config(), ["robot.forearm_scale=3"])
