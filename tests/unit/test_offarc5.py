"""The 5 cm off-arc test set (kind offarc5, issue 11's goal): its goals lie 5 cm off the arc,
radially or in height, the 3 cm set stays as it was, and other offsets under its name are refused."""

import numpy as np
import pytest

from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared import config
from reach.shared.babbling import babble, interest
from reach.shared.evaluation import test_sets


def _offsets(cfg, goals):
    """(n, 2) m: radial and height offset of each goal from the arc."""
    return interest.coordinates(cfg, goals)[:, 1:]


def test_offarc5_goals_lie_5_cm_off_the_arc_and_offarc_stays_3_cm(tmp_path):
    cfg = config.load()
    ds = DatasetStore(tmp_path, run_local(cfg, tmp_path, RunParams("offarc5", 16, 8, 3001)).dataset).load()
    off = _offsets(cfg, ds.goal)
    # one of the two coordinates is +-5 cm, the other 0 (a radial or a vertical offset)
    np.testing.assert_allclose(np.sort(np.abs(off), axis=1), np.tile([0.0, 0.05], (16, 1)), atol=1e-9)
    assert (off[:, 0] != 0).any() and (off[:, 1] != 0).any() and (off < 0).any() and (off > 0).any()
    ends = np.array([ds.episode_hand(k)[-1] for k in range(ds.n_episodes)])
    assert np.linalg.norm(ends - ds.goal, axis=1).max() < 0.005  # the oracle's trajectories reach them
    rng = np.random.default_rng([3001, 0])
    assert np.abs(_offsets(cfg, babble.off_arc_goal(cfg, rng))).max() == pytest.approx(0.03)  # the default set
    assert test_sets.SETS["off-arc goals 5 cm"].kind == "offarc5"
    assert [s.kind for s in test_sets.for_variable("test_set")] == ["test", "heldout", "offarc"]  # E6 as it was


def test_offarc5_with_other_offsets_is_refused_under_its_name(tmp_path):
    cfg = config.load()
    run_local(cfg, tmp_path, RunParams("offarc5", 2, 8, 3001))
    other = config.load(None, ["eval.off_arc5_offsets=[0.06, -0.06]"])
    with pytest.raises(ValueError, match="other parameters"):
        run_local(other, tmp_path, RunParams("offarc5", 2, 8, 3001))
