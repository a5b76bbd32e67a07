"""Obstacles in the map (shared/planning/inhibition.py): an inhibited neuron is never activated
by spreading and never fired by the walk, on synthetic maps; ReachPlanner with a scene leaves
inhibited neurons out of the start and goal images and refuses a target inside an obstacle."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from reach.shared.body import features
from reach.shared.body.scene import scene_from_obstacles
from reach.shared.config import PlanConf
from reach.shared.errors import BadRequest
from reach.shared.learning.model import Model
from reach.shared.planning import GoalImage, PlanGraph, Scratch, StartImage, Wavefront, inhibition, plan_default
from reach.shared.planning.reach_planner import ReachPlanner

CONF = PlanConf()


def edges(n: int, pairs: list[tuple[int, int]]) -> sp.csr_matrix:
    a = np.asarray(pairs)
    return sp.csr_matrix((np.ones(len(a), np.float32), (a[:, 0], a[:, 1])), shape=(n, n))


# 0 -> 1 -> 4 is the short way; 0 -> 2 -> 3 -> 4 goes around neuron 1
DIAMOND = [(0, 1), (1, 4), (0, 2), (2, 3), (3, 4)]


def test_the_walk_goes_around_an_inhibited_neuron():
    g = PlanGraph(edges(5, DIAMOND))
    free = plan_default(g, StartImage.of(0), GoalImage.seeded([4]), CONF)
    assert free.neurons.tolist() == [0, 1, 4]
    blocked = np.zeros(5, bool)
    blocked[1] = True
    s = Scratch(5)
    res = plan_default(g, StartImage.of(0), GoalImage.seeded([4], inhibited=blocked), CONF, s)
    assert res.reached and res.neurons.tolist() == [0, 2, 3, 4]
    assert s.clean
    blocked[[2]] = True  # both ways cut: no path, and still nothing inhibited fired
    res = plan_default(g, StartImage.of(0), GoalImage.seeded([4], inhibited=blocked), CONF)
    assert not res.reached and res.reason == "no_path" and res.neurons.tolist() == [0]


def test_spreading_never_activates_an_inhibited_neuron():
    g = PlanGraph(edges(5, DIAMOND))
    blocked = np.array([False, True, False, False, False])
    wf = Wavefront(g, np.array([4]), np.array([0]), 400, Scratch(5), blocked=blocked)
    active = wf.run_all(100)
    assert active.tolist() == [0, 2, 3, 4] and wf.beta(np.array([1]))[0] == 0.0


@pytest.mark.parametrize("seed", range(20))
def test_an_inhibited_neuron_is_never_fired_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    n = 300
    pairs = [(i, j) for i, j in rng.integers(0, n, size=(1500, 2)) if i != j]
    g = PlanGraph(edges(n, pairs))
    blocked = rng.random(n) < 0.2
    free = np.flatnonzero(~blocked)
    start = rng.choice(free, size=4, replace=False)
    goal = rng.choice(free, size=6, replace=False)
    img = inhibition.goal_image(GoalImage.seeded(goal, rng.integers(0, 5, goal.size)), blocked)
    res = plan_default(g, StartImage.of(start), img, dataclasses.replace(CONF, start_group=2))
    assert not blocked[res.neurons].any()
    for a, b in zip(res.neurons[:-1], res.neurons[1:]):
        assert g.B[a, b] > 0


def test_images_leave_inhibited_neurons_out():
    blocked = np.array([True, False, True, False])
    s = inhibition.start_image(StartImage.of([2, 0, 3, 1]), blocked)
    assert s.neurons.tolist() == [3, 1]
    with pytest.raises(BadRequest) as e:
        inhibition.start_image(StartImage.of([0, 2]), blocked)
    assert e.value.field == "obstacles"
    gi = inhibition.goal_image(GoalImage(neurons=[0, 1, 3], seed_waves=[0, 1, 2], gamma=[1.0, 0.5, 0.2]), blocked)
    assert gi.neurons.tolist() == [1, 3] and gi.seed_waves.tolist() == [1, 2] and gi.gamma.tolist() == [0.5, 0.2]
    assert gi.inhibited is not None and gi.inhibited.tolist() == blocked.tolist()
    with pytest.raises(BadRequest):
        inhibition.goal_image(GoalImage.seeded([0, 2]), blocked)


def test_mask_from_predicted_body_points():
    scene = scene_from_obstacles([{"box": {"centre": [0.35, 0.0, 0.0], "half_size": [0.01, 0.01, 0.01]}}],
                                 margin=0.01)
    hand = np.array([[0.30, 0, 0], [0.35, 0.0, 0.015], [0.35, 0.0, 0.03]])
    m = inhibition.inhibited_mask(hand, np.array([1, 4, 6]), 8, scene)
    assert np.flatnonzero(m).tolist() == [4]  # 0.015 m above the centre: inside the 1 cm margin
    two = np.stack([hand, hand[::-1]], axis=1)  # (Nc, K=2, 3): any point inside inhibits
    assert np.flatnonzero(inhibition.inhibited_mask(two, np.array([1, 4, 6]), 8, scene)).tolist() == [4]
    assert not inhibition.inhibited_mask(hand, np.array([1, 4, 6]), 8, scene_from_obstacles([])).any()
    # the hand's extent around the predicted point (plan.hand_clearance) grows the obstacle further
    wide = inhibition.inhibited_mask(hand, np.array([1, 4, 6]), 8, scene, clearance=0.015)
    assert np.flatnonzero(wide).tolist() == [4, 6]


# --- ReachPlanner with a scene on a synthetic model -----------------------------------------------

HANDS = np.array([[0.30, 0.0, 0.0], [0.35, 0.0, 0.0], [0.32, 0.05, 0.0], [0.37, 0.05, 0.0], [0.40, 0.0, 0.0]])
BOX = [{"box": {"centre": [0.35, 0.0, 0.0], "half_size": [0.01, 0.01, 0.01]}}]


def diamond_model() -> Model:
    """The diamond as a learned model: neuron i predicts joint 0 at 0.1 i rad and the hand at HANDS[i]."""
    n = 5
    W = np.zeros((n, 3), np.float32)
    W[:, 0] = 1.0
    decoded = np.zeros((n, features.DIM), np.float32)
    decoded[:, features.Q.start] = decoded[:, features.CMD_Q.start] = 0.1 * np.arange(n)
    m = Model(version="m-diamond", config={}, dataset_checksum="", norm_lo=np.zeros(23), norm_hi=np.ones(23),
              ae_arch={}, ae_state={}, W=W, res=np.full(2, 0.05), scale=1.0, B=edges(n, DIAMOND), clock=0.0,
              connected=np.arange(n, dtype=np.int64), decoded=decoded, hand=HANDS.astype(np.float32))
    return m


@pytest.fixture
def diamond() -> ReachPlanner:
    return ReachPlanner(diamond_model(), 0.05)


def test_reach_planner_plans_around_the_box(diamond):
    conf = dataclasses.replace(CONF, start_group=1, start_fallback=1, smooth=False)
    q0 = np.zeros(5)
    free = diamond.plan(conf, target=HANDS[4], start_joints=q0)
    assert free.neurons.tolist() == [0, 1, 4] and free.inhibited is None
    scene = scene_from_obstacles(BOX, margin=0.01)
    rp = diamond.plan(conf, target=HANDS[4], start_joints=q0, scene=scene)
    assert rp.reached and rp.neurons.tolist() == [0, 2, 3, 4] and np.flatnonzero(rp.inhibited).tolist() == [1]
    # the start image drops an inhibited neuron: with the box on neuron 0 the start moves on
    conf2 = dataclasses.replace(conf, start_fallback=2)
    on0 = scene_from_obstacles([{"sphere": {"centre": [0.30, 0.0, 0.0], "radius": 0.005}}], margin=0.0)
    assert 0 not in diamond.plan(conf2, target=HANDS[4], start_joints=q0, scene=on0).neurons.tolist()


def test_reach_planner_refuses_a_target_inside_an_obstacle(diamond):
    scene = scene_from_obstacles(BOX, margin=0.01)
    with pytest.raises(BadRequest) as e:
        diamond.plan(CONF, target=[0.35, 0.0, 0.015], start_joints=np.zeros(5), scene=scene)
    assert e.value.field == "obstacles" and "inside" in str(e.value)
    with pytest.raises(BadRequest) as e:
        diamond.plan(dataclasses.replace(CONF, mode="faithful"), target=HANDS[4], start_joints=np.zeros(5),
                     scene=scene)
    assert e.value.field == "obstacles" and "faithful" in str(e.value)


def test_the_clearance_ladder_takes_the_largest_clearance_that_reaches(diamond):
    conf = dataclasses.replace(CONF, start_group=1, start_fallback=1, smooth=False)
    scene = scene_from_obstacles(BOX, margin=0.01)
    q0 = np.zeros(5)
    # 0.02 m: only neuron 1 is inhibited (the others lie >= 0.04 m from the box), the plan goes around
    rp = diamond.plan(dataclasses.replace(conf, clearance_ladder=(0.02,)), target=HANDS[4], start_joints=q0, scene=scene)
    assert rp.reached and rp.clearance == 0.02 and rp.neurons.tolist() == [0, 2, 3, 4]
    # 0.035 m inhibits every neuron (no start, no goal): it falls back to hand_clearance 0
    with pytest.raises(BadRequest):
        diamond.plan(dataclasses.replace(conf, hand_clearance=0.035), target=HANDS[4], start_joints=q0, scene=scene)
    rp = diamond.plan(dataclasses.replace(conf, clearance_ladder=(0.035,)), target=HANDS[4], start_joints=q0, scene=scene)
    assert rp.reached and rp.clearance == 0.0 and rp.neurons.tolist() == [0, 2, 3, 4]
    assert rp.timing_ms["total"] > 0
    # a target inside the obstacle stays refused, whatever the ladder
    with pytest.raises(BadRequest) as e:
        diamond.plan(dataclasses.replace(conf, clearance_ladder=(0.035,)), target=[0.35, 0.0, 0.015],
                     start_joints=q0, scene=scene)
    assert "inside" in str(e.value)


def test_one_pass_of_distances_gives_every_rung_its_mask(diamond):
    """A plan's ladder measures the scene's distances once, up to its largest rung: each rung's
    mask is then the one a pass of its own gives, and the distances are not measured again."""
    scene = scene_from_obstacles(BOX, margin=0.01)
    rungs = (0.035, 0.02, 0.0)
    first = diamond.inhibited(scene, rungs[-1], upto=rungs[0])  # the smallest first: upto sets the cap
    cap, kappa, d = diamond._distances[(scene, "points", "decoded", (5, 1))]
    assert cap == scene.margin + rungs[0] and kappa == 0.0
    got = [diamond.inhibited(scene, c, upto=rungs[0]) for c in rungs[:-1]] + [first]
    assert diamond._distances[(scene, "points", "decoded", (5, 1))][2] is d  # not measured again
    assert diamond.scene_distances(scene, "points", scene.margin) is d  # a smaller cap reuses it
    for c, mask in zip(rungs, got):
        alone = ReachPlanner(diamond_model(), 0.05).inhibited(scene, c)
        np.testing.assert_array_equal(mask, alone)
        np.testing.assert_array_equal(mask, inhibition.inhibited_mask(HANDS, np.arange(5), 5, scene, c))
    assert [int(m.sum()) for m in got] == [5, 1, 1]
    # below the cap the distance is the hand's own signed distance (neuron 1 within the margin: any below it)
    want = scene.signed_distance(HANDS.astype(np.float32).astype(np.float64))  # the model's hands are float32
    far = want >= scene.margin
    np.testing.assert_allclose(d[far], want[far], rtol=0, atol=1e-12)
    assert d[1] < scene.margin
    # a larger cap than the one measured measures again
    assert diamond.scene_distances(scene, "points", 0.2) is not d
    with pytest.raises(ValueError, match="clearance"):  # below the margin the distances stop: refused
        diamond.inhibited(scene, -0.005)
