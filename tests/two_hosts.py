"""Two "hosts" made of network namespaces (issue 15, several hosts), shared by
tests/service/test_two_hosts.py (one run) and benchmarks/campaign_two_hosts.py (several).

``hosts`` makes namespaces A and B joined by a veth pair, addresses only inside them
(``Unavailable`` with the reason where it cannot: not root, no ``ip``). ``Cluster.start`` runs one
router on each, connected as deploy/zenoh-cluster.json5 says, the sims on B and the babbler on A.
``Cluster.run_with_link_down`` runs a babbling client on A and takes the link down for ``down_s``
seconds once the run has started.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from conftest import REPO, Procs
from reach.services.babbler.run import RunParams

# Each namespace has its own network stack, so any port would do; not 7447, the default, so that
# nothing here looks like (or could be mistaken for) a deployment on the host.
PORT = 17447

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
    print(json.dumps({k: out[k] for k in ("dataset", "episodes", "new", "retried", "seconds")}), flush=True)
"""


class Unavailable(RuntimeError):
    """Network namespaces cannot be made here (the message says why)."""


def ip(*args: str) -> None:
    r = subprocess.run(["ip", *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")


@contextlib.contextmanager
def hosts() -> Iterator[dict[str, str]]:
    """Namespaces A and B, veth A <-> B, 10.231.<k>.1 and .2 (k from the pid: runs apart)."""
    if shutil.which("ip") is None or os.geteuid() != 0:
        raise Unavailable("network namespaces need root and iproute2's `ip`")
    tag = f"r{os.getpid() % 100000}"
    a, b, k = f"{tag}A", f"{tag}B", os.getpid() % 250 + 1
    try:
        ip("netns", "add", a)
    except RuntimeError as e:
        raise Unavailable(f"cannot make a network namespace here: {e}") from None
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
    finally:  # deleting a namespace deletes its end of the veth pair, and so the pair
        for ns in (a, b):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def cluster_file(tmp: Path, me: str, other: str, port: int = PORT) -> str:
    """deploy/zenoh-cluster.json5 with this host's and the other host's addresses filled in."""
    text = (REPO / "deploy" / "zenoh-cluster.json5").read_text()
    assert re.search(r"tcp/ROUTER_B_HOST:7447", text), "the cluster file's connect line changed"
    text = text.replace("tcp/0.0.0.0:7447", f"tcp/{me}:{port}").replace("tcp/ROUTER_B_HOST:7447", f"tcp/{other}:{port}")
    path = tmp / f"router-{me}.json5"
    path.write_text(text)
    return str(path)


@dataclass
class Outcome:
    returncode: int
    reply: dict[str, Any] | None  # dataset, episodes, new, retried, seconds
    stored_when_down: int  # episodes on disk when the link went down
    wall_s: float  # the client's whole run, link down included
    err: str  # the client's stderr tail


class Cluster:
    """Router A + babbler on host A, router B + sims 0 and 1 on host B (``procs``' home)."""

    def __init__(self, procs: Procs, h: dict[str, str], port: int = PORT):
        self.procs, self.h, self.port = procs, h, port
        self.in_a, self.in_b = ["ip", "netns", "exec", h["a"]], ["ip", "netns", "exec", h["b"]]
        self.sets_a = [f"zenoh.router=tcp/{h['addr_a']}:{port}"]
        self.sets_b = [f"zenoh.router=tcp/{h['addr_b']}:{port}"]
        procs.sets = []

    def start(self) -> None:
        p, h, tmp = self.procs, self.h, self.procs.tmp
        p.start("router-a", "reach.services.router", "--zenoh-config",
                cluster_file(tmp, h["addr_a"], h["addr_b"], self.port), prefix=self.in_a)
        p.start("router-b", "reach.services.router", "--zenoh-config",
                cluster_file(tmp, h["addr_b"], h["addr_a"], self.port), prefix=self.in_b)
        for sim in ("0", "1"):
            p.start(f"sim-{sim}", "reach.services.sim", "--id", sim, sets=self.sets_b, prefix=self.in_b)
        p.start("babbler", "reach.services.babbler", sets=self.sets_a, prefix=self.in_a)

    def run_with_link_down(self, run: dict, down_s: float = 2.0, after: int = 0, timeout: float = 600.0) -> Outcome:
        """A client on host A asks for ``run``; once it has started and ``after`` of its episodes
        are on disk, the link is down ``down_s``."""
        args = [*self.in_a, sys.executable, "-c", CLIENT, json.dumps(run), *self.sets_a]
        t0 = time.monotonic()
        client = subprocess.Popen(args, cwd=REPO, env=self.procs.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, start_new_session=True)
        try:
            line = client.stdout.readline().strip()
            if line != "started":
                client.kill()
                return Outcome(client.wait(), None, 0, time.monotonic() - t0, line + client.stderr.read()[-3000:])
            eps = self.procs.tmp / "home" / "data" / RunParams(**run).name() / "episodes"
            deadline = time.monotonic() + timeout
            while len(list(eps.glob("ep-*.npz"))) < after and time.monotonic() < deadline:
                time.sleep(0.01)
            ip("-n", self.h["a"], "link", "set", self.h["dev_a"], "down")  # the link between the hosts
            stored = len(list(eps.glob("ep-*.npz")))
            time.sleep(down_s)
            ip("-n", self.h["a"], "link", "set", self.h["dev_a"], "up")
            out, err = client.communicate(timeout=timeout)
        finally:
            if client.poll() is None:
                client.kill()
                client.wait()
        reply = json.loads(out.strip().splitlines()[-1]) if client.returncode == 0 else None
        return Outcome(client.returncode, reply, stored, time.monotonic() - t0, err[-3000:])
