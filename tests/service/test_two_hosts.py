"""Services on two "hosts" (issue 15): two network namespaces joined by a veth pair, addresses
only inside them, one router each, connected as deploy/zenoh-cluster.json5 says
(tests/two_hosts.py; benchmarks/campaign_two_hosts.py repeats it). The sims run on host B, the
babbler on host A; a babbling run from host A drives host B's sims; the link is taken down for
2 s mid-run: the run completes, its dataset the one a run of its seed makes alone. Skips where
network namespaces cannot be made (not root, no `ip`)."""

from __future__ import annotations

import numpy as np
import pytest

import two_hosts as T
from conftest import Procs
from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared import config

RUN = {"episodes": 48, "starts": 8, "seed": 61, "kind": "train"}


@pytest.fixture
def hosts():
    try:
        with T.hosts() as h:
            yield h
    except T.Unavailable as e:
        pytest.skip(str(e))


def test_a_babbling_run_across_two_hosts_survives_the_link_going_down(tmp_path, hosts):
    procs = Procs(tmp_path, T.PORT)
    try:
        c = T.Cluster(procs, hosts)
        c.start()
        o = c.run_with_link_down(RUN, down_s=2.0)
        assert o.returncode == 0, o.err
        assert o.stored_when_down < RUN["episodes"], "the run was over before the link went"
        assert o.reply["episodes"] == RUN["episodes"]
        got = DatasetStore(tmp_path / "home", o.reply["dataset"]).load(verify=True)
        alone = DatasetStore(tmp_path / "alone", run_local(config.load(None, []), tmp_path / "alone",
                                                           RunParams("train", 48, 8, 61)).dataset).load()
        for key, v in alone.arrays().items():
            np.testing.assert_array_equal(got.arrays()[key], v, err_msg=key)
        print(f"\ntwo hosts: the run completed; episodes retried: {o.reply['retried']}")
    finally:
        procs.stop_all()
