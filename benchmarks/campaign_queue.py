"""Load campaign (issue 15): floods on a sim's bounded queue, and requests over the size limit.

    .venv/bin/python benchmarks/campaign_queue.py [--floods 5] [--per-flood 400] [--oversize 20]
        (or: make campaign)

Brings up a router, sim 0 with zenoh.queue_max=2 and sim 1 with the default configuration on a
free loopback port. --floods times: --per-flood fk requests of 0.5 MB each at once on sim 0
(tests/flood.py): how many were answered (the hand checked), answered busy with the retry hint,
or anything else, and the sim's peak resident memory after each flood; then a valid request.
Then --oversize execute requests of 9.6 MB, past the default zenoh.max_request_bytes (8 MiB), on
sim 1, one after another: each must be refused with bad_request naming the payload, its size and
the limit, and sim 1's peak memory must stay about where it was. Writes the section ``queue`` of
docs/benchmarks.md. The short versions are tests/service/test_queue.py and test_limits.py.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import flood as FL  # noqa: E402
from conftest import Procs, free_port  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--floods", type=int, default=5)
    ap.add_argument("--per-flood", dest="per_flood", type=int, default=400)
    ap.add_argument("--oversize", type=int, default=20)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.common.zenoh_io import open_session, wait_alive
    from reach.shared import config
    t0 = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="reach-queue-"))
    procs = Procs(tmp, free_port())
    floods: list[FL.Flood] = []
    hwm0: list[float] = []
    try:
        procs.start("router", "reach.services.router")
        s0 = procs.start("sim-0", "reach.services.sim", "--id", "0", sets=["zenoh.queue_max=2"])
        s1 = procs.start("sim-1", "reach.services.sim", "--id", "1")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), ("sim", "1")], timeout=90)
            start0 = FL.vm_hwm_kb(s0.pid) / 1024
            for i in range(args.floods):
                floods.append(FL.flood(s, s0.pid, sim=0, n=args.per_flood))
                hwm0.append(FL.vm_hwm_kb(s0.pid) / 1024)
                f = floods[-1]
                print(f"flood {i + 1}: {f.ok} answered, {f.busy} busy, {len(f.other)} other, peak {hwm0[-1]:.0f} MiB")
            before1 = FL.vm_hwm_kb(s1.pid) / 1024
            o = FL.oversize(s, 1, cfg.zenoh.max_request_bytes, n=args.oversize)
            after1 = FL.vm_hwm_kb(s1.pid) / 1024
        alive = [n for n in ("sim-0", "sim-1") if procs.procs[n].poll() is None]
    finally:
        procs.stop_all()
    n = args.floods * args.per_flood
    ok, busy, other = sum(f.ok for f in floods), sum(f.busy for f in floods), sum(len(f.other) for f in floods)
    fl = table(["floods x requests (0.5 MB fk, at once)", "answered", "busy (retry hint 0.5 s)", "other", "sim 0's "
                "peak RSS MiB: start, after each flood", "valid request answered after each"],
               [[f"{args.floods} x {args.per_flood}", ok, busy, other,
                 f"{start0:.0f}; " + ", ".join(f"{h:.0f}" for h in hwm0), f"{sum(f.after_ok for f in floods)}/{len(floods)}"]])
    ov = table(["requests over the 8 MiB limit (9.6 MB execute)", "refused naming payload, size and limit", "other",
                "sim 1's peak RSS MiB before -> after", "sim 1 answers after"],
               [[o.sent, o.refused, len(o.other), f"{before1:.0f} -> {after1:.0f}", "yes" if o.after_ok else "no"]])
    print(fl, ov, sep="\n\n")
    others = sorted({x for f in floods for x in f.other} | set(o.other))
    note = (f"sim 0 bounded at zenoh.queue_max=2 (the default is 64), sim 1 at the defaults (queue_max 64, "
            f"max_request_bytes {cfg.zenoh.max_request_bytes}); {n} flood requests ({n * 0.5:.0f} MB) in all. The peak "
            f"RSS is VmHWM, so a flood that grew memory shows in every later figure. Sims alive at the end: "
            f"{', '.join(alive)}. {'Other replies: ' + '; '.join(others) + '. ' if others else ''}"
            f"{time.monotonic() - t0:.0f} s in all.")
    if not args.no_write:
        write_section("queue", fl + "\n\n" + ov, {"title": "floods on a bounded queue, requests over the size limit "
                                                           "(issue 15)", "note": note})
    good = other == 0 and ok + busy == n and busy > 0 and all(f.after_ok for f in floods)
    return 0 if good and o.refused == o.sent and o.after_ok and len(alive) == 2 else 1


if __name__ == "__main__":
    sys.exit(main())
