"""The mode registry (shared/planning/modes): one module and one registry line make a mode, and
ReachPlanner plans with it without knowing it; an unknown plan.mode is a BadRequest."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from reach.shared.body import features
from reach.shared.config import PlanConf
from reach.shared.errors import BadRequest
from reach.shared.learning.model import Model
from reach.shared.planning import MODES, GoalImage, Mode, PlanResult, StartImage, goals, mode_of, plan_default
from reach.shared.planning.reach_planner import ReachPlanner

N = 8


def unit(v: np.ndarray) -> np.ndarray:
    """Map coordinates with the pseudo-feature first (eq. 4): (k, d) -> (k, d + 1) unit rows."""
    v = np.atleast_2d(v)
    return np.hstack([np.sqrt(1 - (v**2).sum(1, keepdims=True)), v]).astype(np.float32)


@pytest.fixture
def model() -> Model:
    """A chain 0 -> 1 -> ... -> 7 whose neuron i predicts joint 0 at 0.1 i rad and the hand at
    x = 0.30 + 0.02 i m (chest frame)."""
    W = unit(np.stack([0.05 * np.arange(N), np.zeros(N)], axis=1))
    B = sp.csr_matrix((np.ones(N - 1, np.float32), (np.arange(N - 1), np.arange(1, N))), shape=(N, N))
    decoded = np.zeros((N, features.DIM), np.float32)
    decoded[:, features.Q.start] = decoded[:, features.CMD_Q.start] = 0.1 * np.arange(N)
    hand = np.zeros((N, 3), np.float32)
    hand[:, 0] = 0.30 + 0.02 * np.arange(N)
    return Model(version="m-test", config={}, dataset_checksum="", norm_lo=np.zeros(23), norm_hi=np.ones(23),
                 ae_arch={}, ae_state={}, W=W, res=np.full(2, 0.05), scale=1.0, B=B, clock=0.0,
                 connected=np.arange(N, dtype=np.int64), decoded=decoded, hand=hand)


class TinyMode(Mode):
    """A test mode: start at the single nearest mover, the goal group unseeded (every goal neuron
    fires at once), default mode's spreading and walk, no smoothing."""

    name = "tiny"
    smooths = False

    def plan(self, graph, start, goal, conf, scratch=None, record=False) -> PlanResult:
        r = plan_default(graph, start, goal, conf, scratch, record)
        return dataclasses.replace(r, mode=self.name)

    def start_image(self, planner, conf, joints, state) -> StartImage:
        return StartImage.of(planner.start_group(joints, state, 1))

    def goal_image(self, planner, target, radius, conf) -> GoalImage:
        idx, _ = goals.target_goal(planner.model, target, radius, 0, planner.tree_hand)
        return GoalImage.seeded(idx, target=target, radius=radius)

    def goal_at(self, neuron: int) -> GoalImage:
        return GoalImage.seeded([neuron])


def test_a_new_mode_is_one_class_and_one_registry_line(model, monkeypatch):
    monkeypatch.setitem(MODES, "tiny", TinyMode())  # the registry line
    rp = ReachPlanner(model)
    conf = dataclasses.replace(PlanConf(), mode="tiny")
    q0 = np.zeros(5)
    q0[0] = 0.11  # nearest mover: neuron 1
    p = rp.plan(conf, target=np.array([0.40, 0.0, 0.0]), start_joints=q0)  # neuron 5's hand
    assert p.mode == "tiny" and p.result.mode == "tiny"
    assert p.reached and p.neurons.tolist() == [1, 2, 3, 4, 5]
    assert p.goal_neurons.tolist() == [5] and p.start_neuron == 1
    # not smoothed: the commanded path is the start and the decoded joints, clipped to the limits
    np.testing.assert_allclose(p.planned_q[1:, 0], 0.1 * np.arange(1, 6), atol=1e-6)
    # the built-in modes are untouched by the new one
    assert rp.plan(PlanConf(), target=np.array([0.40, 0.0, 0.0]), start_joints=q0).mode == "default"


def test_unknown_mode_is_a_bad_request_naming_plan_mode(model):
    with pytest.raises(BadRequest) as e:
        mode_of("nope")
    assert e.value.field == "plan.mode" and "nope" in str(e.value)
    rp = ReachPlanner(model)
    with pytest.raises(BadRequest):
        rp.plan(dataclasses.replace(PlanConf(), mode="nope"), target=np.array([0.40, 0.0, 0.0]),
                start_joints=np.zeros(5))


def test_images_are_frozen_and_typed():
    g = GoalImage.seeded([3, 4], [0, 2])
    assert g.neurons.dtype == np.int64 and g.seed_waves.tolist() == [0, 2] and g.gamma is None
    assert GoalImage.graded([3]).gamma.tolist() == [1.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.neurons = np.zeros(1)  # type: ignore[misc]
    with pytest.raises(TypeError):
        GoalImage([3])  # keyword-only  # type: ignore[misc]
    assert StartImage.of(7).neurons.tolist() == [7]


def test_faithful_goal_is_one_neuron_nearest_the_target_faithful_group_is_the_graded_group(model, monkeypatch):
    """Issue 10, defect 4: faithful mode's goal is the paper's single goal neuron (the connected
    neuron whose decoded hand is nearest the target); faithful-group keeps the graded group."""
    rp = ReachPlanner(model)
    target = np.array([0.30 + 0.02 * 5 + 0.004, 0.0, 0.0])  # neuron 5's hand is 4 mm away
    conf = dataclasses.replace(PlanConf(), mode="faithful", goal_radius=0.05)
    g = rp.goal_of_target(target, conf)
    assert g.neurons.tolist() == [5] and g.gamma.tolist() == [1.0]
    grp = rp.goal_of_target(target, dataclasses.replace(conf, mode="faithful-group"))
    assert grp.neurons.size > 1 and 5 in grp.neurons.tolist() and np.all(grp.gamma > 0)
    monkeypatch.setattr(rp, "start_neuron", lambda joints=None, state=None: 0)  # no encoder in this model
    p = rp.plan(conf, target=target, start_joints=np.zeros(5))
    assert p.reached and int(p.neurons[-1]) == 5 and p.goal_neurons.tolist() == [5]
    assert mode_of("faithful-group").name == "faithful-group" and "faithful-group" in MODES
