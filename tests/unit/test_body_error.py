"""The map's own prediction error (shared/learning/body_error.py): by hand on a few samples, and
as the learner keeps it (learn, online_update, the store)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reach.services.common import store
from reach.shared.body import arm, features
from reach.shared.learning.body_error import body_error, predicted_points, seen_points
from reach.shared.learning.learn import encode_states, learn, neural_map, online_update

from test_learner import _small_cfg, learned_then_updated, synthetic_dataset


def _state(hand_chest, elbow_chest=None, wrist_chest=None) -> np.ndarray:
    """A 29-feature state whose camera saw these chest-frame points (the rest zero)."""
    a = np.zeros(features.DIM + 6)
    a[features.VISION] = arm.chest_to_head(np.asarray(hand_chest, float))
    if elbow_chest is not None:
        a[features.ELBOW] = arm.chest_to_head(np.asarray(elbow_chest, float))
        a[features.WRIST] = arm.chest_to_head(np.asarray(wrist_chest, float))
    return a


def test_body_error_by_hand_the_largest_miss_over_samples_and_points():
    # neurons 3 and 7 are connected (rows 0, 1); neuron 5 fires but has no synapse: no row
    connected = np.array([3, 7])
    pred = np.array([[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]],   # neuron 3: elbow, wrist, hand
                     [[0.0, 0.1, 0.0], [0.1, 0.1, 0.0], [0.2, 0.1, 0.0]]])  # neuron 7
    A = np.stack([_state([0.2, 0.0, 0.03], [0.0, 0.0, 0.0], [0.1, 0.0, 0.0]),   # hand 3 cm off neuron 3's
                  _state([0.2, 0.1, 0.0], [0.0, 0.1, 0.01], [0.1, 0.1, 0.0]),   # elbow 1 cm off neuron 7's
                  _state([0.2, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.05, 0.0])])  # wrist 5 cm off neuron 3's
    fired = np.array([[3, 5], [7, 3], [3, 5]])
    err = body_error(A, fired, connected, pred, "arm")
    assert err.dtype == np.float32 and err.shape == (2,)
    # neuron 3 fired by all three: sample 1 saw neuron 7's body, its elbow 10 cm along y and 1 cm up
    # from neuron 3's
    np.testing.assert_allclose(err, [np.hypot(0.1, 0.01), 0.01], atol=1e-6)
    # the paper's layout: the hand alone
    hand_err = body_error(A[:, :features.DIM], fired, connected, pred[:, 2:], "hand")
    np.testing.assert_allclose(hand_err, [0.1, 0.0], atol=1e-6)
    # an earlier error that is larger stays; one that is smaller gives way
    np.testing.assert_allclose(body_error(A, fired, connected, pred, "arm", prior=np.array([0.0, 0.2])),
                               [np.hypot(0.1, 0.01), 0.2],
                               atol=1e-6)
    with pytest.raises(ValueError, match="fired"):
        body_error(A, fired[:2], connected, pred, "arm")
    with pytest.raises(ValueError, match="prior"):
        body_error(A, fired, connected, pred, "arm", prior=np.zeros(3))


def _recomputed(m, A) -> np.ndarray:
    """The body error of model m over the samples A, fired as the learner fires them."""
    vision = features.vision_of(len(m.norm_lo))
    fired, _ = neural_map(m).firing(encode_states(m, A), int(m.config["bundle"]["phi"]))
    return body_error(A, fired, m.connected, predicted_points(m.decoded, m.hand, vision), vision)


def test_the_learner_keeps_each_neuron_s_body_error_and_the_store_keeps_it(tmp_path):
    ds = synthetic_dataset(30, seed=3)
    cfg = _small_cfg()
    m = learn(ds, cfg)
    assert m.body_error.shape == (len(m.connected),) and m.body_error.dtype == np.float32
    assert (m.body_error > 0).all()  # every connected neuron was fired by some sample, none exactly where it says
    np.testing.assert_allclose(m.body_error, _recomputed(m, ds.states("hand")), rtol=1e-6)
    # the hand it sees against the hand it predicts: in the chest frame, the seen points are the samples'
    np.testing.assert_allclose(seen_points(ds.samples[:4], "hand")[:, 0],
                               arm.head_to_chest(ds.samples[:4, features.VISION].astype(float)))
    store.save_model(tmp_path, m)
    np.testing.assert_array_equal(store.load_model(tmp_path).body_error, m.body_error)
    old = dataclasses.replace(m, version=m.version[:-6] + "000000", body_error=None)  # a model from before
    store.save_model(tmp_path, old)
    assert store.load_model(tmp_path, old.version).body_error is None


def test_an_online_update_keeps_the_larger_error_of_old_and_new_samples():
    ds, cfg, m1, m2 = learned_then_updated(4)
    # the same neurons, autoencoder and decoder: the error over all 30 episodes at once
    np.testing.assert_allclose(m2.body_error, _recomputed(m2, ds.states("hand")), rtol=1e-6)
    assert online_update(dataclasses.replace(m1, body_error=None), ds.subset(np.arange(20, 30)), cfg).body_error is None
