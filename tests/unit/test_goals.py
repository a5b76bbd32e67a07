"""Goal construction (shared/planning/goals.py) on a small hand-made model."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from reach.shared.planning.goals import Unreachable, build_trees, state_goal, target_goal, target_gamma
from reach.shared.learning.model import Model


def unit(v: np.ndarray) -> np.ndarray:
    """Map coordinates with the pseudo-feature first (eq. 4): (k, d) -> (k, d + 1) unit rows."""
    v = np.atleast_2d(v)
    return np.hstack([np.sqrt(1 - (v**2).sum(1, keepdims=True)), v]).astype(np.float32)


@pytest.fixture
def model() -> Model:
    # 6 neurons on a line in a 2-D map; neurons 1 and 4 carry no synapse (not connected)
    u = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0], [0.4, 0.0], [0.5, 0.0]])
    W = unit(u)
    B = sp.csr_matrix((np.ones(3, np.float32), ([0, 2, 3], [2, 3, 5])), shape=(6, 6))
    connected = np.array([0, 2, 3, 5], np.int64)
    hand = np.array([[0.30, 0.0, 0.0], [0.32, 0.0, 0.0], [0.34, 0.0, 0.0], [0.40, 0.0, 0.0]], np.float32)
    return Model(version="m-test", config={}, dataset_checksum="", norm_lo=np.zeros(23), norm_hi=np.ones(23),
                 ae_arch={}, ae_state={}, W=W, res=np.full(2, 0.1), scale=1.0, B=B, clock=0.0,
                 connected=connected, decoded=np.zeros((4, 23), np.float32), hand=hand)


def test_state_goal_is_the_nearest_connected_neuron(model):
    tc, _ = build_trees(model)
    assert state_goal(model, unit([0.41, 0.0])[0], tc) == 5  # nearest overall is 4, not connected
    assert state_goal(model, unit([0.19, 0.0])[0], tc) == 2
    with pytest.raises(ValueError):
        state_goal(model, np.zeros(5), tc)


def test_target_goal_group_and_graded_seeds(model):
    _, th = build_trees(model)
    idx, seeds = target_goal(model, np.array([0.305, 0.0, 0.0]), 0.02, 3, th)
    assert idx.tolist() == [0, 2]  # hands at 0.30 and 0.32 (d = 0.005, 0.015); 0.34 is 0.035 away
    assert seeds.tolist() == [1, 2]  # round(3 * d / 0.02)
    idx, seeds = target_goal(model, np.array([0.32, 0.0, 0.0]), 0.021, 3, th)
    assert idx.tolist() == [0, 2, 3] and seeds.tolist() == [3, 0, 3]  # nearer the target fires earlier
    idx, gamma = target_gamma(model, np.array([0.32, 0.0, 0.0]), 0.021, th)
    np.testing.assert_allclose(gamma, [1 - 0.02 / 0.021, 1.0, 1 - 0.02 / 0.021], atol=1e-5)


def test_target_goal_unreachable_says_how_far(model):
    _, th = build_trees(model)
    with pytest.raises(Unreachable) as e:
        target_goal(model, np.array([0.5, 0.0, 0.0]), 0.02, 3, th)
    assert e.value.distance == pytest.approx(0.10, abs=1e-6)
    assert isinstance(e.value, ValueError) and "10.00 cm" in str(e.value)
    with pytest.raises(ValueError):
        target_goal(model, np.array([np.nan, 0, 0]), 0.02, 3, th)
