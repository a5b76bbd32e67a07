"""The evaluation protocol's pure parts: scoring a reach (shared/evaluation/scoring.py), the
replay baseline's choice (replay.py) and the test sets (test_sets.py)."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared import config
from reach.shared.body import features
from reach.shared.evaluation import replay, scoring, test_sets
from reach.shared.learning.dataset import Dataset


def tiny_dataset() -> Dataset:
    """Four episodes of 3 samples: starts 0, 0, 1, 1; final hands along x."""
    n, E = 3, 4
    samples = np.zeros((n * E, features.DIM))
    for k in range(E):
        samples[k * n:(k + 1) * n, features.CMD_Q] = 0.1 * k + np.linspace(0, 0.3, n)[:, None]
    hand = np.zeros((n * E, 3))
    hand[np.arange(E) * n + n - 1, 0] = [0.1, 0.2, 0.3, 0.4]
    return Dataset(samples, hand, np.arange(0, n * E + 1, n), np.array([0, 0, 1, 1], np.int32), np.zeros((E, 3)),
                   np.zeros((E, 5)), np.arange(E), np.arange(E))


def test_replay_choice_nearest_start_then_nearest_end():
    ds = tiny_dataset()
    starts = np.array([np.zeros(5), np.ones(5)])
    assert replay.choice(ds, starts, np.full(5, 0.1), np.array([0.19, 0, 0])) == 1
    assert replay.choice(ds, starts, np.full(5, 0.1), np.array([0.5, 0, 0])) == 1  # only start 0's episodes
    assert replay.choice(ds, starts, np.full(5, 0.9), np.array([0.0, 0, 0])) == 2
    cmd = replay.commands(ds, 1, np.zeros(5), 0.05, 2.0)
    assert cmd.shape[1] == 10 and len(cmd) >= 41
    assert np.allclose(cmd[0, :5], 0.0) and np.allclose(cmd[-1, :5], ds.episode(1)[-1, features.CMD_Q])


def test_score_and_failed_records():
    t = np.arange(6.0)
    path = np.zeros((6, 5))
    path[:, 0] = t**3 / 100.0
    ex = dict(hand=np.array([[0.0, 0, 0], [0.25, 0, 0], [0.2, 0, 0]]), final_hand=np.array([0.2, 0.0, 0.0]))
    cmd = np.hstack([path, np.zeros((6, 5))])
    r = scoring.score("planner", "E1", "d=3", 2, np.array([0.2, 0.03, 0.0]), np.zeros(5), ex, path, cmd,
                      np.zeros(5), np.ones(5), 0.05, np.zeros(3), steps=5, path_latent=np.array([[0.0, 0], [3, 4]]),
                      reached=True)
    assert list(r) == ["experiment", "condition", "method", "test", "goal", "distance_m", "norm_jerk", "path_jerk",
                       "physical_jerk", "steps", "path_length", "overshoot_m", "reached", "reason", "jerk_scored"]
    # issue 10: norm_jerk on the executed commands, path_jerk on the planned path (the same here)
    assert r["distance_m"] == pytest.approx(0.03) and r["norm_jerk"] == pytest.approx(0.06)
    assert r["path_jerk"] == pytest.approx(0.06) and r["jerk_scored"] is True
    assert r["physical_jerk"] == pytest.approx(0.06 / 0.05**3) and r["path_length"] == pytest.approx(5.0)
    assert r["overshoot_m"] > 0 and r["steps"] == 5 and r["reached"] is True
    f = scoring.failed("faithful", "E1", "d=3", 2, np.array([0.2, 0.0, 0.0]), "no learned hand near")
    assert f["reached"] is False and f["distance_m"] is None and f["error"] == "no learned hand near"
    assert set(r) | {"error"} == set(f)
    assert scoring.METHODS == ("planner", "faithful", "oracle", "replay", "faithful-group", "nn", "lwlr", "corrected",
                               "weighted", "rrtconnect")


def test_test_sets():
    assert [s.label for s in test_sets.for_variable("bundle.phi")] == ["on-arc"]
    e6 = test_sets.for_variable("test_set")
    assert [s.label for s in e6] == ["on-arc", "held-out starts", "off-arc goals"]
    assert [s.kind for s in e6] == ["test", "heldout", "offarc"]
    cfg = config.Config()
    assert np.array_equal(test_sets.start_poses(cfg, test_sets.ON_ARC, 8), test_sets.start_poses(cfg, e6[2], 8))
    assert test_sets.start_poses(cfg, test_sets.HELD_OUT_STARTS, 8).shape == (7, 5)
