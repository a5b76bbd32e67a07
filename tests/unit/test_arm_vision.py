"""The arm layout (ae.vision = arm, issue 13): the sim reports the elbow and wrist as the head
camera sees them, the store keeps them, the learner appends them to a(t) when asked, and the
planner's predicted body becomes the chain shoulder - elbow - wrist - hand."""

from __future__ import annotations

import numpy as np
import pytest

from reach.services.common.store import DatasetStore
from reach.shared import config
from reach.shared.body import arm, features, kinematics
from reach.shared.body.scene import scene_from_obstacles
from reach.shared.body.sim import Sim
from reach.shared.errors import BadRequest
from reach.shared.learning.dataset import Dataset
from reach.shared.planning import inhibition
from reach.shared.planning.reach_planner import rest_state

Q = np.array([0.9, -0.6, -0.2, 1.4, 0.6])


def test_the_layouts():
    assert features.dim_of("hand") == 23 == features.DIM and features.dim_of("arm") == 29 == features.ARM_DIM
    assert features.vision_of(23) == "hand" and features.vision_of(29) == "arm"
    with pytest.raises(ValueError, match="23 .* or 29"):
        features.vision_of(26)
    names = [f["name"] for f in features.describe("arm")]
    assert names[:23] == list(features.NAMES) and names[features.ELBOW] == ["elbow_x", "elbow_y", "elbow_z"]
    assert names[features.WRIST] == ["wrist_x", "wrist_y", "wrist_z"]
    T = 3
    parts = [np.zeros((T, 5))] * 4 + [np.ones((T, 3))]
    a = features.assemble(*parts, elbow_wrist=np.full((T, 6), 2.0))
    assert a.shape == (T, 29) and np.all(a[:, features.VISION] == 1) and np.all(a[:, features.ELBOW] == 2)


def test_the_sim_reports_elbow_and_wrist_in_the_head_frame():
    sim = Sim(config.Config())
    s = sim.reset(Q)
    pts = kinematics.joint_positions(Q)  # rows: shoulder, j2, elbow, wrist, palm, hand
    np.testing.assert_allclose(arm.head_to_chest(s.elbow_wrist[:3]), pts[2], atol=1e-9)
    np.testing.assert_allclose(arm.head_to_chest(s.elbow_wrist[3:]), pts[3], atol=1e-9)
    cmd = np.hstack([np.tile(Q, (6, 1)), np.zeros((6, 5))])
    ex = sim.execute(cmd, start=Q)
    assert ex.elbow_wrist.shape == (6, 6) and "elbow_wrist" in ex.as_dict()
    np.testing.assert_allclose(ex.elbow_wrist[0], s.elbow_wrist, atol=1e-9)
    # the state at rest the planner builds for a start pose agrees with what the sim sees
    a = rest_state(Q, "arm")
    assert a.shape == (29,)
    np.testing.assert_allclose(a[features.ELBOW], s.elbow_wrist[:3], atol=1e-9)
    np.testing.assert_allclose(a[features.VISION], s.hand_head, atol=1e-9)
    assert rest_state(Q).shape == (23,)


def _episode(i: int, with_arm: bool) -> dict:
    rng = np.random.default_rng(i)
    ep = dict(samples=rng.normal(size=(5, 23)), hand=rng.normal(size=(5, 3)), start_id=0, goal=np.zeros(3),
              q_goal=np.zeros(5), seed=i, episode_id=i)
    if with_arm:
        ep["elbow_wrist"] = rng.normal(size=(5, 6))
    return ep


def test_the_store_keeps_elbow_and_wrist_and_old_episodes_still_load(tmp_path):
    store = DatasetStore(tmp_path, "train-x")
    store.write_params({"kind": "train"})
    eps = [_episode(i, True) for i in range(3)]
    for ep in eps:
        store.write_episode(ep)
    assert store.done_ids() == {0, 1, 2}
    store.pack(0.05)
    ds = store.load(verify=True)
    np.testing.assert_array_equal(ds.elbow_wrist, np.concatenate([e["elbow_wrist"] for e in eps]))
    A = ds.states("arm")
    assert A.shape == (15, 29) and np.array_equal(A[:, :23], ds.samples)
    sub = ds.subset(np.array([2, 0]))
    np.testing.assert_array_equal(sub.elbow_wrist[:5], eps[2]["elbow_wrist"])
    both = Dataset.concat([ds, sub])
    assert both.elbow_wrist.shape == (25, 6)
    assert Dataset.from_arrays(ds.arrays()).elbow_wrist.shape == (15, 6)
    # an episode babbled before the sim reported them: the dataset loads, the arm layout says why not
    old = DatasetStore(tmp_path, "train-old")
    old.write_params({"kind": "train"})
    old.write_episode(_episode(0, False))
    old.write_episode(_episode(1, True))
    old.pack(0.05)
    ds_old = old.load()
    assert ds_old.elbow_wrist is None and ds_old.states("hand").shape == (10, 23)
    with pytest.raises(BadRequest) as e:
        ds_old.states("arm")
    assert e.value.field == "ae.vision" and "babble it anew" in str(e.value)


def test_body_points_follow_the_chain():
    hand = np.array([[0.40, 0.30, 0.10]])
    elbow, wrist = np.array([0.05, 0.22, -0.04]), np.array([0.30, 0.26, 0.06])
    ew = np.concatenate([elbow, wrist])[None]
    pts = inhibition.body_points(hand, ew)
    assert pts.shape[0] == 1 and pts.dtype == np.float32
    np.testing.assert_allclose(pts[0, 0], arm.ORIGINS[0], atol=1e-6)  # the shoulder first
    np.testing.assert_allclose(pts[0, -1], hand[0], atol=1e-6)  # the hand last
    gaps = np.linalg.norm(np.diff(pts[0].astype(float), axis=0), axis=1)
    assert gaps.max() <= inhibition.SPACING_M + 1e-6
    for p in (elbow, wrist):  # each joint is one of the points
        assert np.min(np.linalg.norm(pts[0] - p, axis=1)) < 1e-6
    assert inhibition.body_points(hand).shape == (1, 1, 3)


def test_a_box_on_the_forearm_inhibits_only_with_the_arm_body():
    hand = np.array([[0.40, 0.30, 0.10], [0.40, 0.30, 0.10]], np.float32)
    ew = np.array([[0.05, 0.22, -0.04, 0.30, 0.26, 0.06],  # neuron 3: its forearm passes the box
                   [0.05, 0.40, 0.20, 0.30, 0.40, 0.25]], np.float32)  # neuron 5: well away
    mid = 0.5 * (ew[0, :3] + ew[0, 3:])
    scene = scene_from_obstacles([{"box": {"centre": mid.tolist(), "half_size": [0.02] * 3}}], margin=0.01)
    connected = np.array([3, 5])
    assert not inhibition.inhibited_mask(inhibition.body_points(hand), connected, 8, scene).any()
    arm_mask = inhibition.inhibited_mask(inhibition.body_points(hand, ew), connected, 8, scene)
    assert np.flatnonzero(arm_mask).tolist() == [3]


def test_the_prefilter_changes_no_mask():
    """The bounding-box prefilter of inhibited_mask keeps exactly the exact test's answer."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(-0.5, 0.5, size=(4000, 7, 3)).astype(np.float32)
    scene = scene_from_obstacles([{"box": {"centre": [0.1, 0.0, 0.0], "half_size": [0.05, 0.2, 0.03]}},
                                  {"sphere": {"centre": [-0.2, 0.1, 0.2], "radius": 0.08}},
                                  {"capsule": {"from": [0.0, -0.3, -0.2], "to": [0.2, -0.1, -0.2], "radius": 0.04}}],
                                 margin=0.01)
    connected = np.arange(4000) * 2
    for clearance in (0.0, 0.03):
        exact = scene.inside(pts.reshape(-1, 3).astype(np.float64), scene.margin + clearance).reshape(4000, 7).any(axis=1)
        mask = inhibition.inhibited_mask(pts, connected, 8000, scene, clearance)
        assert 0 < exact.sum() < 4000
        np.testing.assert_array_equal(mask[connected], exact)


def _random_chains(seed: int, nc: int = 3000):
    """hand (nc, 3), elbow_wrist (nc, 6) float32 of random arms, and a scene of a box, a sphere and
    a capsule among them (margin 1 cm)."""
    rng = np.random.default_rng(seed)
    hand = rng.uniform([0.2, 0.0, -0.1], [0.6, 0.5, 0.3], size=(nc, 3)).astype(np.float32)
    ew = np.concatenate([rng.uniform([0.0, 0.1, -0.2], [0.2, 0.4, 0.1], size=(nc, 3)),
                         rng.uniform([0.1, 0.1, -0.1], [0.4, 0.5, 0.3], size=(nc, 3))], axis=1).astype(np.float32)
    scene = scene_from_obstacles([{"box": {"centre": [0.35, 0.25, 0.05], "half_size": [0.03, 0.1, 0.02]}},
                                  {"sphere": {"centre": [0.15, 0.3, -0.05], "radius": 0.05}},
                                  {"capsule": {"from": [0.4, 0.0, 0.2], "to": [0.4, 0.4, 0.2], "radius": 0.02}}],
                                 margin=0.01)
    return hand, ew, scene


def test_the_compiled_chain_mask_is_the_points_mask():
    """chain_mask (the kernel, no (Nc, K, 3) points) gives inhibited_mask(body_points(...))."""
    nc = 3000
    hand, ew, scene = _random_chains(9, nc)
    connected = np.arange(nc) + 7
    for clearance in (0.0, 0.04):
        want = inhibition.inhibited_mask(inhibition.body_points(hand, ew), connected, nc + 7, scene, clearance)
        got = inhibition.chain_mask(hand, ew, connected, nc + 7, scene, clearance)
        assert 0 < want.sum() < nc
        np.testing.assert_array_equal(got, want)


def test_one_pass_of_distances_gives_each_clearances_points_mask():
    """inhibition.distances up to a cap, for the hand alone and for the chain: each clearance's
    mask from the one pass is inhibited_mask's at that clearance."""
    nc = 3000
    hand, ew, scene = _random_chains(11, nc)
    connected = np.arange(nc) * 3
    for body, e in ((inhibition.body_points(hand), None), (inhibition.body_points(hand, ew), ew)):
        d = inhibition.distances(hand, e, scene, scene.margin + 0.06, scene.margin)
        for clearance in (0.0, 0.03, 0.06):
            want = inhibition.inhibited_mask(body, connected, 3 * nc, scene, clearance)
            assert 0 < want.sum() < nc
            np.testing.assert_array_equal(inhibition.mask_of(d, connected, 3 * nc, scene.margin + clearance), want)
