"""Curious babbling through the services (services/babbler/curious_services.py): the babbler
executes the episodes on the sims, asks the learner to learn between batches and the planner to
measure competence with the model it learnt; killed mid-run it resumes; the dataset and the
interest record are those of the same run in one process (services/babbler/curious.py)."""

import json
import threading
import time

import numpy as np
import pytest

from reach.services.babbler import curious
from reach.services.common import store
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import call, wait_alive
from reach.shared import config
from reach.shared.wire import codec, keys

TINY = ["ae.max_updates=300", "ae.latent_dim=4", "bundle.phi=2",
        "bundle.online_batch=4"]  # online updates would come every 4 episodes, were curious ones not excluded
RUN = {"episodes": 24, "starts": 8, "seed": 3, "strategy": "curious", "curious_batch": 8}
SERVICES = [("sim", "0"), ("sim", "1"), ("babbler", "0"), ("learner", "0"), ("planner", "0")]


def _batch_fields(b: dict) -> dict:
    """A batch record without the model names (a version names its time of learning)."""
    return {k: v for k, v in b.items() if k not in ("model", "measured_with")}


@pytest.mark.slow
def test_curious_through_the_services_resumes_and_equals_the_local_run(procs, session, tmp_path):
    for i in (0, 1):
        procs.start(f"sim-{i}", "reach.services.sim", "--id", str(i), sets=TINY)
    for name in ("babbler", "learner", "planner"):
        procs.start(name, f"reach.services.{name}", sets=TINY)
    wait_alive(session, SERVICES, timeout=90)
    got, progress = [], []
    sub = session.declare_subscriber(keys.BABBLER_EPISODE, lambda s: got.append(codec.decode_raw(s.payload.to_bytes())))
    sub2 = session.declare_subscriber(keys.BABBLER_PROGRESS, lambda s: progress.append(1))
    home = procs.tmp / "home"
    name = curious.dataset_name(8, 24, 3)
    ds_store = DatasetStore(home, name)
    rec_path = ds_store.root / "curious.json"

    # kill the babbler while it babbles the second batch (after one learnt model), then resume
    first: dict = {}
    t = threading.Thread(target=lambda: first.update(out=_try_call(session)))
    t.start()
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (rec_path.exists() and len(ds_store.done_ids()) > 9):
        time.sleep(0.02)
    procs.kill("babbler")
    stored_before = set(ds_store.done_ids())  # killed: that babbler stores nothing more
    t.join(timeout=60)
    assert isinstance(first.get("out"), Exception), first  # the first call never finished
    partial = json.loads(rec_path.read_text())["batches"]
    assert len(partial) == 1 and 9 < len(ds_store.done_ids()) < 24
    procs.start("babbler-2", "reach.services.babbler", sets=TINY)
    wait_alive(session, [("babbler", "0")], timeout=60)
    out = call(session, keys.BABBLER_RUN, RUN, timeout=600)
    assert out["dataset"] == name and out["episodes"] == 24 and out["batches"] == 3
    assert 0 < out["new"] < 24  # the episodes stored before the kill were not babbled again
    rec = json.loads(rec_path.read_text())
    b = rec["batches"]
    assert [x["first"] for x in b] == [0, 8, 16] and b[0]["model"] == partial[0]["model"]
    assert b[1]["measured_with"] == b[0]["model"] and b[2]["measured_with"] == b[1]["model"]
    assert out["model"] == b[2]["model"]
    svc = ds_store.load(verify=True)
    assert svc.episode_id.tolist() == list(range(24)) and progress
    # every episode babbled after the kill is announced (one stored just before it may have lost its
    # announcement with the killed process: it is kept, not babbled again)
    assert {int(m["episode_id"]) for m in got} >= set(range(24)) - stored_before and all(m["online"] is False for m in got)
    # the learner learnt the batches' models and made no online update of curious episodes
    manifests = [store.model_manifest(home, p.name) for p in store.models_root(home).glob("m-*")]
    assert {x["model"] for x in b} <= {m["version"] for m in manifests}
    assert not [m for m in manifests if "online_episodes" in m["metrics"]]
    assert store.current_version(home) == b[2]["model"]

    # the same run in one process: the same episodes, the same competences, the same interest model
    cfg = config.load(None, procs.sets + TINY)
    local = curious.run_curious(cfg, tmp_path / "local", 24, 8, 3, batch=8)
    loc = DatasetStore(tmp_path / "local", name).load()
    for k, v in loc.arrays().items():
        np.testing.assert_array_equal(v, svc.arrays()[k], err_msg=k)
    assert [_batch_fields(x) for x in b] == [_batch_fields(x) for x in local["batches"]]
    assert b[1]["median_distance_m"] is not None  # competence was measured, not only recorded as missing

    # asked again: nothing to do; asked with another batch size: refused, naming it; still serving
    again = call(session, keys.BABBLER_RUN, RUN, timeout=120)
    assert again["new"] == 0 and json.loads(rec_path.read_text())["batches"] == b
    with pytest.raises(codec.RemoteError, match="curious_batch") as e:
        call(session, keys.BABBLER_RUN, {**RUN, "curious_batch": 6}, timeout=60)
    assert e.value.field == "babble.curious_batch" and "batches of 8" in e.value.message
    sub.undeclare()
    sub2.undeclare()


def _try_call(session):
    try:
        return call(session, keys.BABBLER_RUN, RUN, timeout=600)
    except Exception as e:  # the babbler was killed: no reply
        return e
