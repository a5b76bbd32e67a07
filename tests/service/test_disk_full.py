"""The disk full while an episode or a model is written (issue 15): a small tmpfs is the data
home. The babbler's run and the learner's train end with a clear ``disk_full`` error naming the
file; nothing stored before is damaged (the first model still loads, CURRENT still names it, the
episodes written before are whole); the services keep serving, and once space is freed the same
run resumes to the dataset a run alone makes, and the train succeeds. Skips where a tmpfs cannot
be mounted (not root, or no mount namespace rights)."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

import fault_learner as F
from conftest import Procs, free_port
from reach.services.babbler.run import RunParams, run_local
from reach.services.common import store
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import codec, keys

SIZE_MB = 24  # the tiny home (4 MB), the run, the learner's online models after it, one more model
RUN = {"episodes": 40, "starts": 8, "seed": 31, "kind": "train"}


@pytest.fixture
def small_disk(tmp_path):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={SIZE_MB}m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a {SIZE_MB} MiB tmpfs here: {r.stderr.strip() or r.returncode}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def fill(path, leave: int) -> None:
    """A filler file that leaves ``leave`` bytes free on path's file system."""
    free = shutil.disk_usage(path).free
    with open(path / "filler", "wb") as f:
        f.write(b"\0" * max(0, free - leave))


def test_a_full_disk_is_a_clear_error_and_damages_nothing(tmp_path, small_disk, tiny_models):
    home = small_disk / "home"
    shutil.copytree(tiny_models.parent, home)  # a dataset and a first model
    first = store.current_version(home)
    procs = Procs(tmp_path, free_port())
    procs.env["REACH_HOME"] = str(home)
    try:
        procs.start("router", "reach.services.router")
        procs.start("sim-0", "reach.services.sim", "--id", "0")
        for name in ("babbler", "learner", "planner"):
            procs.start(name, f"reach.services.{name}")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), ("babbler", "0"), ("learner", "0"), ("planner", "0")], timeout=90)
            fill(small_disk, leave=200_000)  # room for some of the run's episodes, not for all of it
            with pytest.raises(codec.RemoteError) as e:
                call(s, keys.BABBLER_RUN, RUN, timeout=300)
            assert e.value.code == "disk_full" and "no space left" in e.value.message, e.value
            name = RunParams("train", 40, 8, 31).name()
            eps = sorted((home / "data" / name / "episodes").glob("ep-*.npz"))
            assert 0 < len(eps) < 40
            for p in eps:  # the episodes written before are whole
                with np.load(p) as z:
                    assert z.files
            with pytest.raises(codec.RemoteError) as e:
                call(s, keys.LEARNER_TRAIN, F.TRAIN, timeout=300)
            assert e.value.code == "disk_full" and "models" in e.value.message, e.value
            assert store.current_version(home) == first and F.whole(home) == [first]
            assert store.partial_models(home) == []  # the failed write cleaned up after itself
            assert call(s, keys.PLANNER_PLAN, {"goal": {"target": [0.45, 0.35, 0.084]}}, timeout=30)["model"] == first
            os.unlink(small_disk / "filler")  # space again: the same run resumes, the train succeeds
            out = call(s, keys.BABBLER_RUN, RUN, timeout=300)
            assert out["episodes"] == 40 and out["new"] == 40 - len(eps)
            got = DatasetStore(home, out["dataset"]).load(verify=True)
            alone = DatasetStore(tmp_path / "alone", run_local(cfg, tmp_path / "alone",
                                                               RunParams("train", 40, 8, 31)).dataset).load()
            for k, v in alone.arrays().items():
                np.testing.assert_array_equal(got.arrays()[k], v, err_msg=k)
            v = call(s, keys.LEARNER_TRAIN, {**F.TRAIN, "dataset": out["dataset"]}, timeout=300)["version"]
            assert store.current_version(home) == v and v in F.whole(home)
    finally:
        procs.stop_all()
