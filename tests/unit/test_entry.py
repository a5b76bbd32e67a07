"""Entering the map (shared/planning/entry.py, plan.entry): a start pose whose nearest neurons
are a bundle with no way to the goal (a sink) still reaches, by a direct move to the reachable
neuron nearest in decoded joints; plan.entry = "none" and plan.entry_max_rad keep the old answer."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from reach.shared.body import features
from reach.shared.config import PlanConf
from reach.shared.learning.model import Model
from reach.shared.planning import entry
from reach.shared.planning.reach_planner import ReachPlanner

# chain A: 0 -> 1 -> 2 -> 3 (3 predicts the hand at the target); chain B: 4 -> 5, a bundle
# near the start that leads elsewhere (5 is a sink); 6: a remembered posture between the start
# and chain A, on no bundle (hand at x 0.80 m)
Q0 = np.array([0.9, 0.7, 0.5, 0.3, 1.0, 1.05, 0.96])  # rad, joint 0 of each neuron's decoded state
HAND_X = np.array([0.30, 0.32, 0.34, 0.36, 0.60, 0.62, 0.80])  # m
START = np.array([1.02, 0.0, 0.0, 0.0, 0.0])
TARGET = np.array([0.36, 0.0, 0.0])
CONF = PlanConf(start_group=1, start_fallback=1, smooth=False, goal_radius=0.005)


@pytest.fixture(scope="module")
def planner() -> ReachPlanner:
    n = len(Q0)
    W = np.zeros((n, 3), np.float32)
    W[:, 1] = 0.1 * np.arange(n)
    W[:, 0] = np.sqrt(1 - W[:, 1] ** 2)
    pre, post = [0, 1, 2, 4], [1, 2, 3, 5]
    B = sp.csr_matrix((np.ones(4, np.float32), (pre, post)), shape=(n, n))
    decoded = np.zeros((n, features.DIM), np.float32)
    decoded[:, features.Q.start] = decoded[:, features.CMD_Q.start] = Q0
    hand = np.zeros((n, 3), np.float32)
    hand[:, 0] = HAND_X
    m = Model(version="m-entry", config={}, dataset_checksum="", norm_lo=np.zeros(23), norm_hi=np.ones(23),
              ae_arch={}, ae_state={}, W=W, res=np.full(n, 0.05), scale=1.0, B=B, clock=0.0,
              connected=np.arange(n, dtype=np.int64), decoded=decoded, hand=hand)
    return ReachPlanner(m)


def test_a_start_in_a_sink_still_reaches(planner: ReachPlanner) -> None:
    p = planner.plan(CONF, target=TARGET, start_joints=START)
    assert p.reached and p.reason == "goal"
    assert p.neurons.tolist() == [0, 1, 2, 3]  # entered at 0, the reachable neuron nearest in joints
    assert p.entry_rad == pytest.approx(0.12, abs=1e-6)
    np.testing.assert_allclose(p.planned_q[0], START)  # the entry move starts at the sensed joints
    np.testing.assert_allclose(p.commands[0, :5], START, atol=1e-9)
    np.testing.assert_allclose(p.commands[-1, 0], 0.3, atol=1e-6)


def test_without_entry_the_plan_has_no_path(planner: ReachPlanner) -> None:
    p = planner.plan(dataclasses.replace(CONF, entry="none"), target=TARGET, start_joints=START)
    assert not p.reached and p.reason == "no_path" and p.entry_rad is None


def test_entry_beyond_its_limit_is_refused(planner: ReachPlanner) -> None:
    p = planner.plan(dataclasses.replace(CONF, entry_max_rad=0.1), target=TARGET, start_joints=START)
    assert not p.reached and p.reason == "no_path"


def test_a_start_the_bundles_leave_makes_no_entry(planner: ReachPlanner) -> None:
    p = planner.plan(CONF, target=TARGET, start_joints=np.array([0.88, 0, 0, 0, 0]))
    assert p.reached and p.entry_rad is None and p.neurons.tolist() == [0, 1, 2, 3]


def test_the_nearest_entry_scales_joints_by_their_range() -> None:
    q_of = np.array([[0.3, 0.0], [0.0, 0.2]])
    # joint 1's range is a tenth of joint 0's: 0.2 rad on it weighs 2 of joint 0's ranges
    order, moves = entry.ranked(np.zeros(2), q_of, np.array([1.0, 0.1]), 10.0)
    assert (order[0], moves[0]) == (0, pytest.approx(0.3))
    order, moves = entry.ranked(np.zeros(2), q_of, np.array([1.0, 0.1]), 0.25)
    assert (order.tolist(), moves.tolist()) == ([1], [pytest.approx(0.2)])
    order, moves = entry.ranked(np.zeros(2), q_of[:0], np.ones(2), 1.0)
    assert order.size == 0 and moves.size == 0


def test_with_obstacles_the_entry_move_is_checked_on_the_map(planner: ReachPlanner) -> None:
    """With a scene the plan still enters the map, unless the direct move passes a posture whose
    remembered neuron is inhibited: from START (joint 0 at 1.02 rad) to the entry neuron 0 (0.9)
    the nearest remembered posture is neuron 6's (0.96 rad, hand at x 0.80 m) half way; a box on
    that hand blocks the move, and every other candidate's move passes it too."""
    from reach.shared.body.scene import Box, Scene
    far = Scene(obstacles=(Box(centre=(0.0, -0.5, 0.5), half_size=(0.01, 0.01, 0.01)),))
    p = planner.plan(CONF, target=TARGET, start_joints=START, scene=far)
    assert p.reached and p.neurons.tolist() == [0, 1, 2, 3] and p.entry_rad == pytest.approx(0.12, abs=1e-6)
    on_6 = Scene(obstacles=(Box(centre=(0.80, 0.0, 0.0), half_size=(0.005, 0.005, 0.005)),))
    mask = planner.inhibited(on_6)
    assert mask[6] and mask.sum() == 1
    p = planner.plan(CONF, target=TARGET, start_joints=START, scene=on_6)
    assert not p.reached and p.reason == "no_path" and p.entry_rad is None


def test_move_is_clear_looks_at_every_step_but_the_start() -> None:
    blocked = np.array([False, True])
    beyond = lambda q: (q[:, 0] > 0.5).astype(np.int64)  # noqa: E731 - neuron 1 remembers the postures past 0.5 rad
    assert entry.move_is_clear(np.zeros(5), np.full(5, 0.4), beyond, blocked)
    assert not entry.move_is_clear(np.zeros(5), np.full(5, 0.51), beyond, blocked)  # the end is checked
    assert not entry.move_is_clear(np.full(5, -0.5), np.full(5, -0.1), lambda q: (q[:, 0] > -0.3).astype(np.int64),
                                   blocked)  # a step on the way
    at_start = lambda q: (np.abs(q[:, 0]) < 1e-12).astype(np.int64)  # noqa: E731 - only the start's posture is blocked
    assert entry.move_is_clear(np.zeros(5), np.full(5, 0.1), at_start, blocked)
    order, moves = entry.ranked(np.zeros(2), np.array([[0.3, 0.0], [0.0, 0.2], [0.05, 0.0]]), np.array([1.0, 0.1]),
                                0.25)
    assert order.tolist() == [2, 1] and moves.tolist() == pytest.approx([0.05, 0.2])


@pytest.mark.parametrize("seed", range(10))
def test_a_failed_plan_keeps_the_set_entry_reachable_spreads_for(seed) -> None:
    """A default-mode plan whose wavefront dies out (or runs out of waves) before the start keeps
    what it reached (PlanResult.reachable, plan.entry = nearest): the set entry.reachable gets by
    spreading again, so the entry move picks from the same candidates without that spreading; with
    obstacles too, and none with plan.entry = none or when the plan reaches."""
    from reach.shared.planning import GoalImage, PlanGraph, Scratch, StartImage, plan_default
    rng = np.random.default_rng(seed)
    n = 400
    pre, post = rng.integers(0, n, size=(2, 700))
    keep = pre != post
    g = PlanGraph(sp.csr_matrix((rng.uniform(0.1, 1.0, keep.sum()).astype(np.float32), (pre[keep], post[keep])),
                                shape=(n, n)))
    blocked = rng.random(n) < 0.1 if seed % 2 else None
    conf = PlanConf(start_group=1, max_waves=6 if seed % 3 == 0 else 400)  # some run out of waves
    failed = 0
    for _ in range(20):
        goal_n = rng.choice(n, 3, replace=False)
        if blocked is not None:
            blocked[goal_n] = False
        goal = GoalImage(neurons=np.sort(goal_n), seed_waves=np.array([0, 1, 2]), inhibited=blocked)
        res = plan_default(g, StartImage.of(int(rng.integers(n))), goal, conf, Scratch(n))
        if res.reason in ("no_path", "max_waves"):
            failed += 1
            np.testing.assert_array_equal(np.sort(res.reachable), entry.reachable(g, goal, conf.max_waves, Scratch(n)))
            none = plan_default(g, StartImage.of(int(res.neurons[0])), goal, dataclasses.replace(conf, entry="none"))
            assert none.reachable is None
        else:
            assert res.reachable is None
    assert failed > 0


@pytest.mark.parametrize("seed", range(6))
def test_the_first_ranked_are_the_whole_rankings_first(seed) -> None:
    """ranked(first=k) gives the first k of the whole ranking, ties in distance in the candidates'
    order (many equal distances here), moves included."""
    rng = np.random.default_rng(seed)
    q_of = np.round(rng.uniform(-0.5, 0.5, size=(2000, 5)), 1)  # coarse: many ties
    span = np.array([1.0, 1.0, 0.5, 2.0, 1.0])
    d = np.einsum("ij,ij->i", q_of / span, q_of / span)
    ok = np.abs(q_of).max(axis=1) <= 0.4
    want = np.argsort(np.where(ok, d, np.inf), kind="stable")[:ok.sum()]  # the stable ranking of the whole set
    for first in (1, 16, 500, None):
        pos, mv = entry.ranked(np.zeros(5), q_of, span, 0.4, first=first)
        np.testing.assert_array_equal(pos, want[:first])
        np.testing.assert_array_equal(mv, np.abs(q_of[want[:first]]).max(axis=1))
