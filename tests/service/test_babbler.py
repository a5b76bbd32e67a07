"""The babbler: on-arc episodes, durable and reproducible datasets, parallel sims, a sim killed mid-run."""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import babble_clients as BC
from conftest import REPO
from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import call, wait_alive
from reach.shared.wire import codec, keys
from reach.shared import config
from reach.shared.babbling import task


def check_on_arc(cfg, ds):
    for k in range(ds.n_episodes):
        hand = ds.episode_hand(k)
        d = task.distance_to_arc(cfg, hand[[0, -1]])
        assert np.all(d < cfg.task.on_arc_tol_m), (k, d)


def test_local_run_on_arc_reproducible_and_loadable(tmp_path):
    cfg = config.load()
    s = run_local(cfg, tmp_path / "a", RunParams("train", 24, 8, 5))
    ds = DatasetStore(tmp_path / "a", s.dataset).load(verify=True)
    assert ds.n_episodes == 24 and ds.samples.shape[1] == 23
    assert sorted(ds.start_id.tolist()) == sorted([i % 8 for i in range(24)])
    check_on_arc(cfg, ds)
    # a second run with the same seed gives the same data; another seed does not
    s2 = run_local(cfg, tmp_path / "b", RunParams("train", 24, 8, 5))
    ds2 = DatasetStore(tmp_path / "b", s2.dataset).load()
    for k, v in ds.arrays().items():
        np.testing.assert_array_equal(v, ds2.arrays()[k])
    ds3 = DatasetStore(tmp_path / "c", run_local(cfg, tmp_path / "c", RunParams("train", 24, 8, 6)).dataset).load()
    assert not np.array_equal(ds3.goal, ds.goal)


def test_test_sets_use_another_seed_and_no_variation(tmp_path):
    cfg = config.load()
    s = run_local(cfg, tmp_path, RunParams("test", 16, 8, cfg.babble.test_seed))
    ds = DatasetStore(tmp_path, s.dataset).load()
    check_on_arc(cfg, ds)
    tr = DatasetStore(tmp_path, run_local(cfg, tmp_path, RunParams("train", 16, 8, cfg.babble.seed)).dataset).load()
    assert not np.any(np.isclose(ds.goal[:, None, :], tr.goal[None, :, :]).all(-1))


def test_resume_after_a_crash_loses_and_duplicates_nothing(tmp_path):
    cfg = config.load()
    home = tmp_path / "crash"
    env = {**os.environ, "REACH_HOME": str(home), "RERUN": "off"}
    p = subprocess.Popen([sys.executable, "-m", "reach.services.cli", "babble", "--local", "--episodes", "150", "--starts", "8",
                          "--seed", "3"], cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    store = DatasetStore(home, RunParams("train", 150, 8, 3).name())
    deadline = time.monotonic() + 60
    while len(store.done_ids()) < 10 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    # a crash can leave a temporary file behind; a broken episode file is redone too
    (store.episodes_dir / ".ep-999999.npz.x.tmp").write_bytes(b"partial")
    partial = store.done_ids()
    assert 0 < len(partial) < 150 and not (store.root / "dataset.npz").exists()
    broken = store.episode_path(max(partial))
    broken.write_bytes(b"not an npz")
    partial = store.done_ids()
    s = run_local(cfg, home, RunParams("train", 150, 8, 3))
    assert s.new == 150 - len(partial)
    assert not list(store.episodes_dir.glob(".*.tmp"))
    resumed = store.load(verify=True)
    clean = DatasetStore(tmp_path / "clean", run_local(cfg, tmp_path / "clean", RunParams("train", 150, 8, 3)).dataset).load()
    assert resumed.episode_id.tolist() == list(range(150))
    for k, v in clean.arrays().items():
        np.testing.assert_array_equal(v, resumed.arrays()[k])


def test_resume_refuses_other_parameters(tmp_path):
    cfg = config.load()
    run_local(cfg, tmp_path, RunParams("train", 4, 1, 1))
    other = config.load(None, ["babble.via_sigma=0.5"])
    with pytest.raises(ValueError, match="other parameters"):
        run_local(other, tmp_path, RunParams("train", 4, 1, 1))


def test_service_survives_a_sim_killed_mid_run(procs, session, cfg):
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    procs.start("sim-1", "reach.services.sim", "--id", "1")
    procs.start("babbler", "reach.services.babbler")
    wait_alive(session, [("sim", "0"), ("sim", "1"), ("babbler", "0")], timeout=60)
    got, progress = [], []
    sub = session.declare_subscriber(keys.BABBLER_EPISODE, lambda s: got.append(codec.decode_raw(s.payload.to_bytes())))
    sub2 = session.declare_subscriber(keys.BABBLER_PROGRESS, lambda s: progress.append(1))

    def killer():
        while len(got) < 15:
            time.sleep(0.01)
        procs.kill("sim-1")  # SIGKILL in the middle of its episode
        time.sleep(1.0)
        procs.start("sim-1b", "reach.services.sim", "--id", "1")  # "supervisord" brings it back

    t = threading.Thread(target=killer)
    t.start()
    out = call(session, keys.BABBLER_RUN, {"episodes": 80, "starts": 8, "seed": 11}, timeout=300)
    t.join()
    sub.undeclare()
    sub2.undeclare()
    assert out["episodes"] == 80 and out["new"] == 80
    ds = DatasetStore(procs.tmp / "home", out["dataset"]).load(verify=True)
    assert ds.episode_id.tolist() == list(range(80))
    assert sorted({int(m["episode_id"]) for m in got}) == list(range(80)) and progress
    check_on_arc(cfg, ds)
    # the same seed in one process gives the same data: the kill changed nothing
    ref = DatasetStore(procs.tmp / "ref", run_local(cfg, procs.tmp / "ref", RunParams("train", 80, 8, 11)).dataset).load()
    for k, v in ref.arrays().items():
        np.testing.assert_array_equal(v, ds.arrays()[k])
    # a bad request gets a clear error and the babbler keeps serving
    with pytest.raises(codec.RemoteError, match="starts"):
        call(session, keys.BABBLER_RUN, {"episodes": 5, "starts": 3}, timeout=30)
    with pytest.raises(codec.RemoteError, match="unknown field"):
        call(session, keys.BABBLER_RUN, {"episodes": 5, "starts": 1, "speed": 3}, timeout=30)


def test_eight_concurrent_babble_clients_on_two_sims_get_their_own_episodes(procs, session, cfg, tmp_path):
    """8 clients ask for babbling runs at once (seeds 21-28): all complete, and each dataset is
    the one a run of its own seed makes alone in one process (no episode of another run in it,
    none missing, none twice)."""
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    procs.start("sim-1", "reach.services.sim", "--id", "1")
    procs.start("babbler", "reach.services.babbler")
    wait_alive(session, [("sim", "0"), ("sim", "1"), ("babbler", "0")], timeout=60)
    seeds = list(range(21, 29))
    out = BC.run_clients(session, seeds, episodes=6, timeout=600)
    assert [out[s].error for s in seeds] == [None] * 8
    for seed in seeds:
        assert out[seed].reply["episodes"] == 6
        assert BC.differs_from_alone(cfg, procs.tmp / "home", out[seed], 6, tmp_path / f"alone-{seed}") == [], seed


def test_service_babbles_a_chained_set_on_two_sims_as_in_process(procs, session, cfg):
    """A chained run through the babbler on two sims (episodes of one chain run on either, in any
    order) is the one a run in one process makes: each episode starts from its predecessor's plan,
    never from the other sim's sensed state. An unknown strategy is refused, naming the field."""
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    procs.start("sim-1", "reach.services.sim", "--id", "1")
    procs.start("babbler", "reach.services.babbler")
    wait_alive(session, [("sim", "0"), ("sim", "1"), ("babbler", "0")], timeout=60)
    out = call(session, keys.BABBLER_RUN, {"episodes": 8, "starts": 8, "seed": 12, "strategy": "chained",
                                           "chain_length": 4}, timeout=300)
    assert out["dataset"] == "train-chained4-s8-n8-seed12" and out["new"] == 8
    got = DatasetStore(procs.tmp / "home", out["dataset"]).load(verify=True)
    ref = DatasetStore(procs.tmp / "ref", run_local(cfg, procs.tmp / "ref",
                                                    RunParams("train", 8, 8, 12, "chained", 4)).dataset).load()
    for k, v in ref.arrays().items():
        np.testing.assert_array_equal(got.arrays()[k], v, err_msg=k)
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.BABBLER_RUN, {"episodes": 5, "starts": 8, "strategy": "zigzag"}, timeout=30)
    assert e.value.code == "bad_request" and e.value.field == "strategy"
