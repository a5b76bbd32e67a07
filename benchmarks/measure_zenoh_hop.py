"""What a Zenoh query costs on this machine, and what the router hop adds (issue 14: "measure what
the router hop costs"; "a client may connect to the planner directly").

Four processes on loopback, each its own Python: a router; a service answering a 3 kB reply (a
plan reply's size) as a Zenoh client of the router, as reach's services are; the same service as
a peer that also listens on its own port, so that a client can reach it without the router; and
this client, sending 500-byte queries one at a time on three routes:

    via router, service a client   client -> router -> service (reach's deployment)
    via router, service a peer     the same route, the service in peer mode
    direct, service a peer         client -> service (the service's own endpoint)

The routes take turns in rounds (which goes first rotates), so that the machine's drift falls on
all three alike. Prints median / p99 round trips (to the first reply, where reach's
zenoh_io.call returns) and the range of the rounds' medians, and writes section zenoh_hop of
docs/benchmarks.md. The router and the services are killed by PID on every exit of this process
short of SIGKILL. The processes and Zenoh's own threads share this machine's 2 cores.

    .venv/bin/python benchmarks/measure_zenoh_hop.py [--queries 2000] [--rounds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from results import table, write_section  # noqa: E402

KEY = "bench/zenoh_hop"


def _conf(mode: str, connect: list[str] = (), listen: list[str] = ()):
    import zenoh
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps(list(connect)))
    c.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return c


def serve(role: str, a: int, b: int) -> None:
    """A router on port a, or the service (client: of the router; peer: also listening on b),
    answering on KEY/<role>."""
    import zenoh
    if role == "router":
        s = zenoh.open(_conf("router", listen=[f"tcp/127.0.0.1:{a}"]))
    else:
        s = zenoh.open(_conf("client", connect=[f"tcp/127.0.0.1:{a}"]) if role == "client" else
                       _conf("peer", connect=[f"tcp/127.0.0.1:{a}"], listen=[f"tcp/127.0.0.1:{b}"]))
        reply = bytes(3000)

        def answer(q) -> None:
            with q:  # the query is finalised as the context ends, as reach's services do
                q.reply(q.key_expr, reply)

        queryable = s.declare_queryable(f"{KEY}/{role}", answer)  # noqa: F841 - kept for the session's life
    print("ready", flush=True)
    try:
        while True:
            time.sleep(3600)
    finally:
        s.close()


def start(role: str, a: int, b: int, procs: list[subprocess.Popen]) -> None:
    """Start ``serve(role, a, b)`` as a process of its own (appended to ``procs``, for the caller
    to kill by PID) and wait until it says it is ready."""
    p = subprocess.Popen([sys.executable, __file__, "--serve", role, str(a), str(b)], stdout=subprocess.PIPE, text=True)
    procs.append(p)
    ready, _, _ = select.select([p.stdout], [], [], 30.0)
    if not ready or p.stdout.readline().strip() != "ready":
        raise SystemExit(f"the zenoh {role} did not start within 30 s")


class Route:
    """A client session on one route: the port it connects to, the service's key."""

    def __init__(self, name: str, port: int, key: str) -> None:
        import zenoh
        self.name, self.key = name, key
        self.s = zenoh.open(_conf("client", connect=[f"tcp/127.0.0.1:{port}"]))
        deadline = time.monotonic() + 10
        while self._one() is None:  # until the route is up
            if time.monotonic() > deadline:
                raise SystemExit(f"no answer on {key} through port {port}")
        self.times: list[float] = []
        self.rounds: list[float] = []

    def _one(self):
        return next(iter(self.s.get(self.key, payload=bytes(500), timeout=5.0)), None)

    def run(self, n: int, keep: bool) -> None:
        """n queries, one at a time, each timed to its first reply; kept unless warming up."""
        ts = []
        for _ in range(n):
            t = time.perf_counter()
            r = self._one()
            ts.append(time.perf_counter() - t)
            if r is None or r.ok is None:
                raise SystemExit(f"a query on {self.key} got no reply")
        if keep:
            self.times += ts
            self.rounds.append(float(np.median(ts)))


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs since boot (/proc/stat): the share the hypervisor took."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return v[7], sum(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--queries", type=int, default=2000, help="per route, over all rounds")
    ap.add_argument("--rounds", type=int, default=10, help="the routes take turns, this many times")
    ap.add_argument("--warmup", type=int, default=200, help="untimed queries per route first")
    ap.add_argument("--serve", nargs=3, metavar=("ROLE", "A", "B"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.serve:
        serve(a.serve[0], int(a.serve[1]), int(a.serve[2]))
        return
    from conftest import free_port
    pa = free_port()
    pb = free_port()
    while pb == pa:
        pb = free_port()
    procs: list[subprocess.Popen] = []
    # SIGTERM / SIGHUP (a timeout, a cancelled job) end this process through the finally below,
    # which kills the router and the services by PID
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: sys.exit(1))

    rows = []
    try:
        for role in ("router", "client", "peer"):
            start(role, pa, pb, procs)
        time.sleep(0.5)
        routes = [Route("via router, service a client", pa, f"{KEY}/client"),
                  Route("via router, service a peer", pa, f"{KEY}/peer"),
                  Route("direct, service a peer", pb, f"{KEY}/peer")]
        for r in routes:
            r.run(a.warmup, keep=False)
        per = max(1, a.queries // a.rounds)
        st0, tot0 = cpu_times()
        for k in range(a.rounds):
            for r in routes[k % 3:] + routes[:k % 3]:
                r.run(per, keep=True)
        st1, tot1 = cpu_times()
        steal = 100.0 * (st1 - st0) / max(1, tot1 - tot0)
        print(f"steal (CPU time the hypervisor took) during the timed rounds: {steal:.1f} %")
        for r in routes:
            t = 1e3 * np.array(r.times)
            rows.append([r.name, f"{np.median(t):.3f}", f"{np.percentile(t, 99):.3f}",
                         f"{1e3 * min(r.rounds):.3f}-{1e3 * max(r.rounds):.3f}"])
            print(f"{r.name}: median {rows[-1][1]} ms, p99 {rows[-1][2]} ms, round medians {rows[-1][3]} ms",
                  flush=True)
            r.s.close()
    finally:
        for p in procs:
            p.kill()
            p.wait()
    write_section("zenoh_hop", table(["route", "median (ms)", "p99 (ms)", "round medians (ms)"], rows), dict(
        title="zenoh_hop (issue 14: a query's round trip, and the router hop)",
        note=(f"`benchmarks/measure_zenoh_hop.py --queries {a.queries} --rounds {a.rounds}`: four processes on "
              "loopback (a router; a service replying 3 kB as the router's client, as reach's are; the same as a "
              "peer also listening on its own port; this client, sending 500 B queries one at a time), "
              "zenoh-python; the three routes take turns in rounds; round trip to the first reply. The processes "
              f"share {os.cpu_count()} cores; the hypervisor took {steal:.1f} % of the CPU time (steal, /proc/stat) meanwhile.")))


if __name__ == "__main__":
    main()
