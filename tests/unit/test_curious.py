"""A curious babbling run in process (services/babbler/curious.py): real sim, real learning, the
competence measured with the model of the batch before, goals around the arc, and a resume that
redoes nothing."""

from __future__ import annotations

import json

import numpy as np

from reach.services.babbler import curious
from reach.services.common import store
from reach.shared import config
from reach.shared.babbling import interest

TINY = ["ae.max_updates=300", "ae.latent_dim=4", "bundle.phi=2"]


def test_a_curious_run_measures_competence_between_batches_and_resumes(tmp_path):
    cfg = config.override(config.load(), TINY)
    rec = curious.run_curious(cfg, tmp_path, episodes=24, starts=8, seed=3, batch=8)
    b = rec["batches"]
    assert [x["first"] for x in b] == [0, 8, 16] and sum(x["n"] for x in b) == 24
    assert b[0]["measured_with"] is None and b[0]["median_distance_m"] is None  # nothing learnt yet
    assert b[1]["measured_with"] == b[0]["model"] and b[2]["measured_with"] == b[1]["model"]
    assert b[2]["counts"] and sum(b[2]["counts"]) == 16  # two batches of competences recorded
    # each batch's record keeps the competences as they were then (not the later batches' too)
    assert [sum(map(len, x["competence"])) for x in b] == [0, 8, 16]
    assert abs(sum(b[2]["weights"]) - 1.0) < 1e-4  # rounded to 6 digits in the record
    ds = store.DatasetStore(tmp_path, curious.dataset_name(8, 24, 3)).load()
    assert ds.n_episodes == 24
    space = interest.GoalSpace.around_arc(cfg)
    c = interest.coordinates(cfg, ds.goal)
    assert np.abs(c[:, 1:]).max() <= 0.1 + 1e-9 and np.abs(c[:, 1:]).max() > 0.02  # off the arc too
    assert np.bincount(interest.region_of(space, cfg, ds.goal[:8]), minlength=space.n_regions).tolist() == b[0]["regions"]
    # the hand reached each goal: the oracle babbled there
    ends = np.array([ds.episode_hand(k)[-1] for k in range(ds.n_episodes)])
    assert np.linalg.norm(ends - ds.goal, axis=1).max() < 0.01
    before = json.loads((store.data_root(tmp_path) / curious.dataset_name(8, 24, 3) / "curious.json").read_text())
    again = curious.run_curious(cfg, tmp_path, episodes=24, starts=8, seed=3, batch=8)
    assert again["batches"] == before["batches"]  # resumed: every batch was done


def test_curious_is_refused_where_episodes_must_be_planned_up_front(tmp_path):
    import pytest
    from reach.services.babbler.run import BabbleRun, RunParams
    from reach.shared.errors import BadRequest
    p = RunParams("train", 100, 8, 1, "curious")
    assert p.name() == curious.dataset_name(8, 100, 1)  # the curious run's dataset
    with pytest.raises(BadRequest, match="plans each batch") as e:
        BabbleRun(config.load(), tmp_path, p).prepare()
    assert e.value.field == "strategy"
