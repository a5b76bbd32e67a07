"""Fuzz campaign (issue 15): bad requests on every queryable of the real services, 12,232 by
default (tests/fuzz_requests.py makes them; tests/service/test_fuzz.py is the CI's 1,232).

    .venv/bin/python benchmarks/campaign_fuzz.py [--per-target 1112] [--seed N]   (or: make campaign)

Brings up a router, sim 0, babbler, learner, planner (a tiny model stored first), evaluator and
reacher on a free loopback port under a temporary REACH_HOME, sends each queryable its share of
requests (hypothesis, seeded from --seed, not derandomised: each campaign explores anew), and
counts per queryable: requests, error replies by code, findings (fuzz_requests.verdict: no
reply, an ok reply, ``internal``, an error naming no field), whether the process survived and
whether a valid request is answered as before. Writes the section ``fuzz`` of docs/benchmarks.md; exits 1
on any finding (the first, shrunk, is printed).
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import fuzz_requests as F  # noqa: E402
from conftest import Procs, free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def campaign(session, procs: Procs, name: str, t: F.Target, n: int, seed: int) -> dict:
    """Fuzz one target with ``n`` examples; its figures."""
    from hypothesis import HealthCheck, given, seed as hseed, settings, strategies as st
    codes: collections.Counter = collections.Counter()
    findings: list[str] = []
    ms: list[float] = []
    shrunk: list[bytes] = []
    proc = procs.procs[F.program(t.service)]
    try:
        before = F.valid_answer(session, name)
    except Exception as e:  # noqa: BLE001 - an earlier target broke it: report, go on
        before = f"failed: {e}"

    @hseed(seed)
    @settings(max_examples=n, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def fuzz(data):
        payload = data.draw(F.payloads(t))
        t0 = time.perf_counter()
        reply = F.ask(session, t.key, payload)
        ms.append(1e3 * (time.perf_counter() - t0))
        v = F.verdict(reply)
        if reply is not None and reply.err is not None and v is None:
            from reach.shared.wire import codec
            codes[codec.decode_raw(reply.err.payload.to_bytes())["error"]["code"]] += 1
        if v is not None:
            findings.append(v)
            shrunk[:] = [payload[:300]]  # hypothesis shrinks: the last failing payload is the smallest
        assert v is None, v

    t0 = time.monotonic()
    first = ""
    try:
        fuzz()
    except AssertionError as e:  # hypothesis shrank it: the minimal failing request
        first = f"{str(e).splitlines()[0]} (payload {shrunk[0]!r})" if shrunk else str(e).splitlines()[0]
    except Exception as e:  # noqa: BLE001 - a campaign reports, it does not stop
        first = f"{type(e).__name__}: {e}"
    try:
        same = F.valid_answer(session, name) == before
    except Exception as e:  # noqa: BLE001
        same, first = False, first or f"valid request after the fuzz failed: {e}"
    return dict(requests=len(ms), codes=codes, findings=len(findings), first=first, alive=proc.poll() is None,
                same=same, seconds=time.monotonic() - t0, p50=float(np.median(ms)) if ms else 0.0,
                p99=float(np.percentile(ms, 99)) if ms else 0.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-target", type=int, default=1112, help="requests per queryable (11 of them)")
    ap.add_argument("--seed", type=int, default=int(time.time()) % 100000)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.common.zenoh_io import open_session, wait_alive
    from reach.shared import config
    os.environ["RERUN"] = "off"  # nothing recorded, in this process either
    tmp = Path(tempfile.mkdtemp(prefix="reach-fuzz-"))
    print(f"fuzz campaign in {tmp}: a tiny model first")
    models = make_tiny_models(tmp / "model-home")
    procs = Procs(tmp, free_port())
    rows, total = {}, collections.Counter()
    t_all = time.monotonic()
    try:
        procs.start("router", "reach.services.router")
        F.start_stack(procs, models)
        with open_session(config.load(None, procs.sets), connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), *[(n, "0") for n in F.SERVICES[1:]]], timeout=120)
            for name, t in F.targets(str(tmp / "eval-out")).items():
                r = rows[name] = campaign(s, procs, name, t, args.per_target, args.seed)
                total.update(r["codes"])
                print(f"{name:16s} {r['requests']:6d} requests  findings {r['findings']}  alive {r['alive']}  "
                      f"valid after {r['same']}  {r['seconds']:.0f} s  {dict(r['codes'])}  {r['first']}")
    finally:
        procs.stop_all()
    n = sum(r["requests"] for r in rows.values())
    bad = sum(r["findings"] for r in rows.values())
    crashed = sum(not r["alive"] for r in rows.values())
    wrong = sum(not r["same"] for r in rows.values())
    print(f"{n} requests, {bad} findings, {crashed} processes lost, {wrong} services answering wrong afterwards, "
          f"{time.monotonic() - t_all:.0f} s")
    tab = table(["queryable", "requests", "error replies (by code)", "findings", "process survived",
                 "valid request answered as before", "p50 / p99 reply ms", "s"],
                [[k, r["requests"], ", ".join(f"{c} {m}" for c, m in r["codes"].most_common()), r["findings"],
                  "yes" if r["alive"] else "NO", "yes" if r["same"] else "NO", f"{r['p50']:.1f} / {r['p99']:.1f}",
                  f"{r['seconds']:.0f}"] for k, r in rows.items()]
                + [["all", n, ", ".join(f"{c} {m}" for c, m in total.most_common()), bad,
                    f"{len(rows) - crashed}/{len(rows)}", f"{len(rows) - wrong}/{len(rows)}", "", ""]])
    for r in rows.values():  # the findings quote requests: no control characters in the markdown
        r["first"] = "".join(c if c.isprintable() else repr(c)[1:-1] for c in r["first"])
    note = (f"hypothesis seed {args.seed}. Every request is bad by construction (tests/fuzz_requests.py); a finding is "
            "no reply within 30 s, an ok reply, code internal, or an error naming no field. "
            + ("First findings: " + "; ".join(f"{k}: {r['first']}" for k, r in rows.items() if r["first"])
               if any(r["first"] for r in rows.values()) else "No findings."))
    if not args.no_write:
        write_section("fuzz", tab, {"title": "fuzz campaign (issue 15)", "note": note})
    return 1 if bad or crashed or wrong else 0


if __name__ == "__main__":
    sys.exit(main())
