"""Load campaign (issue 15): 50 concurrent clients x 200 plans through the router.

    .venv/bin/python benchmarks/campaign_load.py [--clients 50] [--per-client 200] [--home HOME]
    (or: make campaign)

Brings up a router and the planner (the CURRENT model of --home, else a tiny model stored first)
on a free loopback port; asks each of 60 plan requests once, alone (the answers every later one
must equal, and one client's throughput: the baseline); then --clients client threads over
--sessions Zenoh sessions in this process, each sending --per-client requests one after another
(tests/load_plans.py). Counts failures (no reply in time, an error reply; busy replies are
retried after their retry_after_s and counted apart) and wrong answers, reports p50/p99 latency,
throughput against the lone client's, and the planner's resident memory from the first 1,000
plans to the end. Writes the section ``load`` of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import load_plans as L  # noqa: E402
from conftest import Procs, free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--per-client", dest="per_client", type=int, default=200)
    ap.add_argument("--sessions", type=int, default=10)
    ap.add_argument("--home", help="REACH_HOME with a CURRENT model (default: a tiny model)")
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.common.zenoh_io import open_session, wait_alive
    from reach.shared import config
    tmp = Path(tempfile.mkdtemp(prefix="reach-load-"))
    procs = Procs(tmp, free_port())
    if args.home:
        procs.env["REACH_HOME"] = str(Path(args.home).resolve())
    else:
        shutil.copytree(make_tiny_models(tmp / "model-home"), tmp / "home" / "models")
    try:
        procs.start("router", "reach.services.router")
        planner = procs.start("planner", "reach.services.planner")
        cfg = config.load(None, procs.sets)
        sessions = [open_session(cfg, connect_timeout_ms=10000) for _ in range(args.sessions)]
        try:
            wait_alive(sessions[0], [("planner", "0")], timeout=120)
            reqs = L.requests(cfg, 60)
            want = [L.answer(L.ask(sessions[0], r, 60)) for r in reqs]
            keep = [k for k, w in enumerate(want) if w[0] not in ("none", "error")]
            reqs, want = [reqs[k] for k in keep], [want[k] for k in keep]
            lone = L.run(sessions[:1], reqs, want, clients=1, per_client=len(reqs) * 3, planner_pid=planner.pid)
            load = L.run(sessions, reqs, want, clients=args.clients, per_client=args.per_client,
                         planner_pid=planner.pid)
            alive = planner.poll() is None
        finally:
            for s in sessions:
                s.close()
    finally:
        procs.stop_all()
    lat, one = np.array(load.latency_ms), np.array(lone.latency_ms)
    tput, tput1 = load.plans / load.seconds, lone.plans / lone.seconds
    mem0 = [kb for n, kb in load.rss_kb if n >= 1000] or [load.rss_kb[0][1]]  # as Load.rss_change
    rows = [[f"{args.clients} x {args.per_client}", load.plans, load.failed, load.wrong, load.busy,
             f"{np.median(lat):.1f} / {np.percentile(lat, 99):.1f}", f"{tput:.0f}",
             f"{np.median(one):.1f} / {np.percentile(one, 99):.1f}", f"{tput1:.0f}", f"{tput / tput1:.2f}",
             f"{mem0[0] / 1024:.0f} -> {load.rss_kb[-1][1] / 1024:.0f} ({100 * load.rss_change(1000):+.1f} %)",
             "yes" if alive else "no"]]
    head = ["clients x plans", "plans", "failed", "wrong", "busy (retried)", "p50 / p99 ms", "plans/s",
            "lone client p50 / p99 ms", "lone plans/s", "throughput ratio", "planner RSS MiB, plan 1000 -> end",
            "same process"]
    body = table(head, rows)
    print(body)
    model = f"the CURRENT model of {args.home}" if args.home else "a tiny model (tests/conftest.py make_tiny_models)"
    note = (f"{args.clients} client threads over {args.sessions} Zenoh sessions in one process, through the "
            f"router, each sending plans one after another ({len(reqs)} distinct requests, no execute), on "
            f"{model}; planner workers: 4. Wrong = an answer not equal to the one the planner gave the same "
            f"request alone; the lone client is the baseline of the same run. {load.seconds:.0f} s.")
    if not args.no_write:
        write_section("load", body, {"title": "load campaign (issue 15)", "note": note})
    return 0 if (load.failed == 0 and load.wrong == 0 and alive) else 1


if __name__ == "__main__":
    sys.exit(main())
