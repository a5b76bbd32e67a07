"""Services on two "hosts" (issue 15): two network namespaces joined by a veth pair, addresses
only inside them, one router each, connected as deploy/zenoh-cluster.json5 says. The sims run on
host B, the babbler on host A; a babbling run from host A drives host B's sims; the link is taken
down for 2 s mid-run: the run completes, its dataset the one a run of its seed makes alone.
Skips where network namespaces cannot be made (not root, no `ip`)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import REPO, Procs
from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared import config

RUN = {"episodes": 48, "starts": 8, "seed": 61, "kind": "train"}
PORT = 7447  # each namespace has its own network stack: nothing else listens there

CLIENT = r"""
import json, sys, zenoh
from reach.services.common.zenoh_io import call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import keys
cfg = config.load(None, sys.argv[2:])
with open_session(cfg, connect_timeout_ms=10000) as s:
    wait_alive(s, [("babbler", "0"), ("sim", "0"), ("sim", "1")], timeout=60)
    started = []
    sub = s.declare_subscriber(keys.BABBLER_PROGRESS, lambda m: started or (started.append(1), print("started", flush=True)))
    out = call(s, keys.BABBLER_RUN, json.loads(sys.argv[1]), timeout=600)
    print(json.dumps({k: out[k] for k in ("dataset", "episodes", "new")}), flush=True)
"""


def ip(*args: str) -> None:
    r = subprocess.run(["ip", *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")


@pytest.fixture
def hosts():
    """Namespaces A and B, veth A <-> B, 10.231.<k>.1 and .2 (k from the pid: tests apart)."""
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.skip("network namespaces need root and iproute2's `ip`")
    tag = f"r{os.getpid() % 100000}"
    a, b, k = f"{tag}A", f"{tag}B", os.getpid() % 250 + 1
    try:
        ip("netns", "add", a)
    except RuntimeError as e:
        pytest.skip(f"cannot make a network namespace here: {e}")
    try:
        ip("netns", "add", b)
        ip("link", "add", f"{tag}a", "type", "veth", "peer", "name", f"{tag}b")
        ip("link", "set", f"{tag}a", "netns", a)
        ip("link", "set", f"{tag}b", "netns", b)
        for ns, dev, addr in ((a, f"{tag}a", f"10.231.{k}.1"), (b, f"{tag}b", f"10.231.{k}.2")):
            ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            ip("-n", ns, "link", "set", dev, "up")
            ip("-n", ns, "link", "set", "lo", "up")
        yield dict(a=a, b=b, dev_a=f"{tag}a", addr_a=f"10.231.{k}.1", addr_b=f"10.231.{k}.2")
    finally:
        for ns in (a, b):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def cluster_file(tmp, me: str, other: str) -> str:
    """deploy/zenoh-cluster.json5 with this host's and the other host's addresses filled in."""
    text = (REPO / "deploy" / "zenoh-cluster.json5").read_text()
    text = text.replace("tcp/0.0.0.0:7447", f"tcp/{me}:{PORT}").replace("ROUTER_B_HOST", other)
    assert re.search(rf"tcp/{re.escape(other)}:7447", text), "the cluster file's connect line changed"
    path = tmp / f"router-{me}.json5"
    path.write_text(text)
    return str(path)


def test_a_babbling_run_across_two_hosts_survives_the_link_going_down(tmp_path, hosts, tiny_models):
    h = hosts
    procs = Procs(tmp_path, PORT)
    in_a, in_b = ["ip", "netns", "exec", h["a"]], ["ip", "netns", "exec", h["b"]]
    sets_a, sets_b = [f"zenoh.router=tcp/{h['addr_a']}:{PORT}"], [f"zenoh.router=tcp/{h['addr_b']}:{PORT}"]
    procs.sets = []
    try:
        procs.start("router-a", "reach.services.router", "--zenoh-config", cluster_file(tmp_path, h["addr_a"], h["addr_b"]),
                    prefix=in_a)
        procs.start("router-b", "reach.services.router", "--zenoh-config", cluster_file(tmp_path, h["addr_b"], h["addr_a"]),
                    prefix=in_b)
        for sim in ("0", "1"):
            procs.start(f"sim-{sim}", "reach.services.sim", "--id", sim, sets=sets_b, prefix=in_b)
        procs.start("babbler", "reach.services.babbler", sets=sets_a, prefix=in_a)
        args = [*in_a, sys.executable, "-c", CLIENT, json.dumps(RUN), *sets_a]  # the client, on host A
        client = subprocess.Popen(args, cwd=REPO, env=procs.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        try:
            line = client.stdout.readline().strip()
            assert line == "started", line + client.stderr.read()[-3000:]
            ip("-n", h["a"], "link", "set", h["dev_a"], "down")  # the link between the hosts, 2 s
            eps = tmp_path / "home" / "data" / RunParams("train", 48, 8, 61).name() / "episodes"
            assert len(list(eps.glob("ep-*.npz"))) < RUN["episodes"], "the run was over before the link went"
            time.sleep(2.0)
            ip("-n", h["a"], "link", "set", h["dev_a"], "up")
            out, err = client.communicate(timeout=600)
        finally:
            if client.poll() is None:
                client.kill()
        assert client.returncode == 0, err[-3000:]
        res = json.loads(out.strip().splitlines()[-1])
        assert res["episodes"] == RUN["episodes"]
        cfg = config.load(None, [])
        got = DatasetStore(tmp_path / "home", res["dataset"]).load(verify=True)
        alone = DatasetStore(tmp_path / "alone", run_local(cfg, tmp_path / "alone",
                                                           RunParams("train", 48, 8, 61)).dataset).load()
        for key, v in alone.arrays().items():
            np.testing.assert_array_equal(got.arrays()[key], v, err_msg=key)
        log = procs.log("babbler")
        print(f"\ntwo hosts: the run completed; episodes retried: {log.count('requeued')}")
    finally:
        procs.stop_all()
