"""The learned inverse-model baselines (shared/evaluation/inverse_models.py): issue 10."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from reach.shared import config
from reach.shared.body import arm, kinematics
from reach.shared.evaluation import inverse_models as im


def babbled(n: int = 4000, seed: int = 0) -> im.Babbled:
    rng = np.random.default_rng(seed)
    mid = arm.LIMITS[:5].mean(axis=1)
    q = mid + rng.uniform(-0.3, 0.3, size=(n, 5))
    hand = kinematics.fk_hand(q)
    return im.Babbled(hand=hand, q=q, tree=cKDTree(hand))


def test_nn_goal_is_the_nearest_babbled_sample():
    d = babbled(500)
    target = d.hand[123] + 1e-5
    assert np.array_equal(im.nn_goal(d, target), d.q[123])


def test_lwlr_recovers_a_linear_map_exactly_and_beats_nn_on_kinematics():
    rng = np.random.default_rng(1)
    h = rng.uniform(-0.1, 0.1, size=(300, 3))
    A, b = rng.normal(size=(3, 5)), np.array([0.1, -0.2, 0.3, 0.0, 0.05])
    lin = im.Babbled(hand=h, q=b + h @ A, tree=cKDTree(h))
    g = np.array([0.01, -0.02, 0.03])
    assert im.lwlr_goal(lin, g, 40, 0.05) == pytest.approx(b + g @ A, abs=1e-4)
    d = babbled()
    targets = kinematics.fk_hand(arm.LIMITS[:5].mean(axis=1) + np.random.default_rng(2).uniform(-0.2, 0.2, (40, 5)))
    nn = np.median(np.linalg.norm(kinematics.fk_hand(np.stack([im.nn_goal(d, t) for t in targets])) - targets, axis=1))
    assert im.lwlr_score(d, targets, 32, 0.02) < nn


def test_choose_lwlr_takes_the_grid_minimum():
    d = babbled(1500)
    val = d.hand[:10] + 0.002
    c = im.choose_lwlr(d, val, ks=(4, 32), bandwidths=(0.01, 0.05))
    assert len(c["grid"]) == 4 and c["score_m"] == min(r[2] for r in c["grid"])
    assert [c["k"], c["bandwidth"], c["score_m"]] in c["grid"]
    with pytest.raises(ValueError):
        im.lwlr_goal(d, val[0], 0, 0.01)


def test_commands_are_a_minimum_jerk_move_from_the_start():
    cfg = config.Config()
    q0, q1 = np.zeros(5), np.array([0.3, -0.2, 0.1, 0.4, 0.0])
    cmd = im.commands(q0, q1, cfg)
    assert cmd.shape[1] == 10 and cmd.shape[0] >= round(cfg.task.min_duration_s / cfg.task.dt) + 1
    assert cmd[0, :5] == pytest.approx(q0) and cmd[-1, :5] == pytest.approx(q1)
    assert cmd[0, 5:] == pytest.approx(np.zeros(5)) and cmd[-1, 5:] == pytest.approx(np.zeros(5), abs=1e-12)
