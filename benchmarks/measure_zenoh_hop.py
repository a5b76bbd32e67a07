"""What a Zenoh query costs on this machine, and what the router hop adds (issue 14: "measure what
the router hop costs"; "a client may connect to the planner directly").

Three processes on loopback, each its own Python: a router, a service answering a 3 kB reply (a
plan reply's size) on one key, and a client sending 500-byte queries, one at a time. The
service runs as a Zenoh client of the router (as reach's services do), then as a peer that also
listens on its own port, so that the client can connect to it directly, without the router:

    via router, service a client   client -> router -> service (reach's deployment)
    via router, service a peer     the same route, the service in peer mode
    direct                         client -> service (the service's own endpoint)

Prints median / p99 round trips of --queries queries after --warmup, and writes section
zenoh_hop of docs/benchmarks.md. Processes are killed by PID whatever happens.

    .venv/bin/python benchmarks/measure_zenoh_hop.py [--queries 2000]
"""

from __future__ import annotations

import argparse
import json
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
    """A router on port a, or the service (mode client: of the router; peer: also listening on b)."""
    import zenoh
    if role == "router":
        s = zenoh.open(_conf("router", listen=[f"tcp/127.0.0.1:{a}"]))
    else:
        s = zenoh.open(_conf("client", connect=[f"tcp/127.0.0.1:{a}"]) if role == "client" else
                       _conf("peer", connect=[f"tcp/127.0.0.1:{a}"], listen=[f"tcp/127.0.0.1:{b}"]))
        reply = bytes(3000)
        s.declare_queryable(KEY, lambda q: q.reply(q.key_expr, reply))
    print("ready", flush=True)
    try:
        while True:
            time.sleep(3600)
    finally:
        s.close()


def query(port: int, n: int, warmup: int) -> np.ndarray:
    """Round trips (s) of n queries after warmup from a client session connected to port."""
    import zenoh
    s = zenoh.open(_conf("client", connect=[f"tcp/127.0.0.1:{port}"]))
    try:
        deadline = time.monotonic() + 10
        while not list(s.get(KEY, payload=bytes(500), timeout=1.0)):  # until the route is up
            if time.monotonic() > deadline:
                raise SystemExit(f"no answer on {KEY} through port {port}")
        ts = []
        for i in range(n + warmup):
            t = time.perf_counter()
            r = list(s.get(KEY, payload=bytes(500), timeout=5.0))
            ts.append(time.perf_counter() - t)
            if not r or r[0].ok is None:
                raise SystemExit("a query got no reply")
        return np.array(ts[warmup:])
    finally:
        s.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--queries", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--serve", nargs=3, metavar=("ROLE", "A", "B"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.serve:
        serve(a.serve[0], int(a.serve[1]), int(a.serve[2]))
        return
    from conftest import free_port
    pa, pb = free_port(), free_port()
    procs: list[subprocess.Popen] = []

    def start(role: str) -> subprocess.Popen:
        p = subprocess.Popen([sys.executable, __file__, "--serve", role, str(pa), str(pb)], stdout=subprocess.PIPE,
                             text=True)
        procs.append(p)
        if p.stdout.readline().strip() != "ready":
            raise SystemExit(f"{role} did not start")
        return p

    rows = []
    try:
        start("router")
        for role, ways in (("client", [("via router, service a client", pa)]),
                           ("peer", [("via router, service a peer", pa), ("direct, service a peer", pb)])):
            svc = start(role)
            time.sleep(0.5)
            for name, port in ways:
                t = 1e3 * query(port, a.queries, a.warmup)
                rows.append([name, f"{np.median(t):.3f}", f"{np.percentile(t, 99):.3f}"])
                print(f"{name}: median {rows[-1][1]} ms, p99 {rows[-1][2]} ms", flush=True)
            svc.kill()
            svc.wait()
    finally:
        for p in procs:
            p.kill()
            p.wait()
    write_section("zenoh_hop", table(["route", "median (ms)", "p99 (ms)"], rows), dict(
        title="zenoh_hop (issue 14: a query's round trip, and the router hop)",
        note=(f"`benchmarks/measure_zenoh_hop.py --queries {a.queries}`: three processes on loopback (router; a service "
              "replying 3 kB; a client sending 500 B queries one at a time), zenoh-python; the service a client of "
              "the router as reach's are, then a peer also listening on its own port, reached through the router "
              "and directly.")))


if __name__ == "__main__":
    main()
