"""The learned forward model of the body (shared/learning/forward_model.py): it learns where the
camera sees the body from joints and seen points alone, deterministically; the learner keeps its
body per neuron (ae.body_model = forward), the store and an online update keep it, and the
planner inhibits on it with plan.body_source = forward (and refuses it on a model without one).

Forward kinematics appears here only as the judge that makes the samples and checks the answers,
as the sim does; the model and the planner never call it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reach.services.common import store
from reach.shared.body import arm, features, kinematics
from reach.shared.body.scene import Scene, Sphere
from reach.shared.errors import BadRequest
from reach.shared.learning import forward_model
from reach.shared.learning.learn import learn, online_update
from reach.shared.planning import inhibition
from reach.shared.planning.reach_planner import ReachPlanner

from test_learner import _small_cfg, synthetic_dataset


def _seen_states(q: np.ndarray) -> np.ndarray:
    """(K, 29) states at joints q (K, 5): measured joints and the elbow, wrist and hand the camera
    sees there (FK, the judge), the rest zero."""
    fk = kinematics.joint_positions(q)
    A = np.zeros((len(q), features.ARM_DIM))
    A[:, features.Q] = q
    A[:, features.ELBOW] = arm.chest_to_head(fk[:, 2])
    A[:, features.WRIST] = arm.chest_to_head(fk[:, 3])
    A[:, features.VISION] = arm.chest_to_head(fk[:, 5])
    return A


def _joints(n: int, seed: int) -> np.ndarray:
    """n joint vectors (5,) rad drawn inside the middle half of each joint's range."""
    lo, hi = arm.LIMITS[:arm.N_ACTIVE, 0], arm.LIMITS[:arm.N_ACTIVE, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 4
    return mid + half * np.random.default_rng(seed).uniform(-1, 1, (n, arm.N_ACTIVE))


def test_it_learns_the_seen_body_from_joints_and_samples_alone():
    q = _joints(20000, 0)
    A = _seen_states(q)
    conf = forward_model.ForwardConf(hidden=128, updates=4000, threads=1)
    state, report = forward_model.fit(A, np.arange(len(q)) // 50, "arm", conf)  # episodes of 50 samples
    q_new = _joints(2000, 1)  # joints it never saw
    seen = np.stack([arm.head_to_chest(_seen_states(q_new)[:, s]) for s in (features.ELBOW, features.WRIST,
                                                                            features.VISION)], axis=1)
    d = np.linalg.norm(forward_model.predict(state, q_new) - seen, axis=2)  # (2000, 3) m
    spread = np.linalg.norm(seen - seen.mean(axis=0), axis=2)  # what knowing nothing of the joints misses by
    print(f"\nmedian error per point {100 * np.median(d, 0)} cm, p99 {100 * np.percentile(d, 99, 0)}; "
          f"spread {100 * np.median(spread, 0)} cm; report {report}")
    # when written: 0.27 / 0.33 / 0.39 cm median (elbow / wrist / hand), p99 1.1-1.6 cm; spread 12-31 cm
    assert (np.median(d, axis=0) < 0.008).all()  # under a centimetre at the median, every point
    assert (np.percentile(d, 99, axis=0) < 0.03).all()
    assert (np.median(d, axis=0) < 0.1 * np.median(spread, axis=0)).all()
    assert report["rows_test"] > 0 and len(report["test_error_cm"]["median"]) == 3
    assert max(report["test_error_cm"]["median"]) < 0.8  # cm, held-out episodes (0.40 when written)


def test_the_same_samples_give_the_same_weights():
    A = _seen_states(_joints(500, 2))
    ep = np.arange(500) // 25
    conf = forward_model.ForwardConf(hidden=16, updates=40)
    (s1, _), (s2, _) = forward_model.fit(A, ep, "arm", conf), forward_model.fit(A, ep, "arm", conf)
    assert s1.keys() == s2.keys()
    for k in s1:
        np.testing.assert_array_equal(s1[k], s2[k])
    hand_only, _ = forward_model.fit(A[:, :features.DIM], ep, "hand", conf)  # the paper's layout: the hand alone
    assert forward_model.predict(hand_only, A[:3, features.Q]).shape == (3, 1, 3)
    with pytest.raises(ValueError, match="q must be"):
        forward_model.predict(s1, np.zeros((3, 4)))


@pytest.fixture(scope="module")
def forward_learned():
    """30 synthetic episodes (the paper's layout), learned with ae.body_model = forward from the
    first 20, then updated online with the last 10."""
    ds = synthetic_dataset(30, seed=4)
    cfg = _small_cfg(**{"ae.body_model": "forward", "ae.forward_updates": 200, "ae.forward_hidden": 16})
    m1 = learn(ds.subset(np.arange(20)), cfg)
    return ds, cfg, m1, online_update(m1, ds.subset(np.arange(20, 30)), cfg)


def test_the_learner_keeps_the_forward_body_and_the_store_and_an_update_keep_it(tmp_path, forward_learned):
    ds, cfg, m1, m2 = forward_learned
    assert m1.forward_body.shape == (len(m1.connected), 1, 3) and m1.forward_body.dtype == np.float32
    np.testing.assert_array_equal(m1.forward_body, forward_model.neuron_bodies(m1.forward_state, m1.decoded))
    assert m1.metrics["forward_model"]["updates"] == 200
    store.save_model(tmp_path, m1)
    back = store.load_model(tmp_path)
    np.testing.assert_array_equal(back.forward_body, m1.forward_body)
    assert back.forward_state.keys() == m1.forward_state.keys()
    for k, v in m1.forward_state.items():
        np.testing.assert_array_equal(back.forward_state[k], v)
    # the update keeps the network and predicts at its own connected neurons' joints
    assert m2.forward_state is m1.forward_state and len(m2.forward_body) == len(m2.connected)
    np.testing.assert_array_equal(m2.forward_body, forward_model.neuron_bodies(m1.forward_state, m2.decoded))
    plain = learn(ds.subset(np.arange(20)), _small_cfg())  # the default: the decoder's body alone
    assert plain.forward_state is None and plain.forward_body is None
    store.save_model(tmp_path, plain)
    assert store.load_model(tmp_path, plain.version).forward_body is None


def test_the_planner_inhibits_on_the_forward_body_only_when_asked(forward_learned):
    _, cfg, m1, _ = forward_learned
    rp = ReachPlanner(m1, cfg.task.dt)
    hand_fm = m1.forward_body[:, 0]
    far = np.linalg.norm(hand_fm - m1.hand, axis=1)
    k = int(np.argmax(far))  # the neuron whose two bodies disagree most: a sphere on its forward hand
    assert far[k] > 0.02
    scene = Scene(obstacles=(Sphere(centre=tuple(map(float, hand_fm[k])), radius=0.5 * float(far[k])),), margin=0.0)
    fwd = rp.inhibited(scene, 0.0, "points", source="forward")
    dec = rp.inhibited(scene, 0.0, "points")
    row = int(m1.connected[k])
    assert fwd[row] and not dec[row]
    for source, hand in (("forward", hand_fm), ("decoded", m1.hand)):
        want = inhibition.mask_of(inhibition.distances(hand, None, scene, 0.0, 0.0), m1.connected, rp.graph.n, 0.0)
        np.testing.assert_array_equal(rp.inhibited(scene, 0.0, "points", source=source), want)
    plain = ReachPlanner(dataclasses.replace(m1, forward_state=None, forward_body=None), cfg.task.dt)
    conf = dataclasses.replace(cfg.plan, body_source="forward")
    with pytest.raises(BadRequest, match="ae.body_model = forward") as e:
        plain.plan(conf, target=m1.hand[0], start_joints=m1.decoded[0, features.Q])
    assert e.value.field == "plan.body_source"
