"""The disk full while an episode or a model is written (issue 15): a small tmpfs is the data
home (tests/fault_disk.py; benchmarks/campaign_disk_full.py does it several times). The babbler's
run and the learner's train end with a clear ``disk_full`` error naming the file; nothing stored
before is damaged (every file's checksum as before, the first model still loads, CURRENT still
names it, the episodes written before are whole); the services keep serving, and once space is
freed the same run resumes to the dataset a run alone makes, and the train succeeds. Skips where
a tmpfs cannot be mounted (not root, or no mount namespace rights)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import fault_disk as D
import fault_learner as F
from conftest import Procs, free_port
from reach.services.babbler.run import RunParams, run_local
from reach.services.common import store
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import open_session, wait_alive
from reach.shared import config

SIZE_MB = 24  # the tiny home (4 MB), the run, the learner's online models after it, one more model
RUN = {"episodes": 40, "starts": 8, "seed": 31, "kind": "train"}


@pytest.fixture
def small_disk(tmp_path):
    try:
        with D.small_disk(tmp_path / "disk", SIZE_MB) as mnt:
            yield mnt
    except D.Unavailable as e:
        pytest.skip(str(e))


def test_a_full_disk_is_a_clear_error_and_damages_nothing(tmp_path, small_disk, tiny_models):
    home = small_disk / "home"
    shutil.copytree(tiny_models.parent, home)  # a dataset and a first model
    first = store.current_version(home)
    procs = Procs(tmp_path, free_port())
    procs.env["REACH_HOME"] = str(home)
    try:
        procs.start_core()
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), ("babbler", "0"), ("learner", "0"), ("planner", "0")], timeout=90)
            # room for some of the run's episodes, not for all of it
            t = D.trial(s, small_disk, home, RUN, leave=200_000)
            assert t.clear(t.babble_error, "no space left"), t.babble_error
            assert 0 < t.stored < 40 and t.torn_episodes == 0  # the episodes written before are whole
            assert t.clear(t.train_error, "models"), t.train_error
            assert t.damaged == [] and t.current_kept and t.first == first and t.planner_model == first
            assert t.resumed["episodes"] == 40 and t.resumed["new"] == 40 - t.stored
            got = DatasetStore(home, t.resumed["dataset"]).load(verify=True)
            alone = DatasetStore(tmp_path / "alone", run_local(cfg, tmp_path / "alone",
                                                               RunParams("train", 40, 8, 31)).dataset).load()
            for k, v in alone.arrays().items():
                np.testing.assert_array_equal(got.arrays()[k], v, err_msg=k)
            assert store.current_version(home) == t.trained and t.trained in F.whole(home)
    finally:
        procs.stop_all()
