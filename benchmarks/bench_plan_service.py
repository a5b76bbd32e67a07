"""Planner latency over Zenoh next to the same plans in process: what the service adds.

    .venv/bin/python benchmarks/bench_plan_service.py --model /tmp/rh/home [--tests 300]

Not collected by pytest. Starts a router and a planner service on a free loopback port (the
tests' conftest.Procs, REACH_HOME = --model, so the service loads that home's CURRENT model;
rerun logging off), waits for the planner's liveliness token, loads the same model here (torch on
one thread, as in the service), then sends N plan requests for held-out goals with explicit start joints
({goal: {target}, start: {joints}}). Each request is planned both here (ReachPlanner.plan) and
through the service, alternating which goes first, so that both see the same load.

Prints, median / p99 ms: the in-process plan, the plan as timed inside the service
(timing_ms.total), the round trip, the added cost (round trip - in-process, and per request
round trip - the service's own plan time: Zenoh, msgpack codec and schema check, the worker
queue), the codec alone (request encode + schema decode, reply encode + decode, measured here)
and a planner/status round trip (the transport floor for a tiny message), then the added time's
parts: the client's request encode and reply decode (the remote plan runs zenoh_io.call's steps,
each timed), the service's wait for a worker and its request decode (the reply's timing_ms.queued
and request_decode), and the rest (Zenoh both ways, the reply's encode, the handler outside the
plan's own timing). The aim is <= 1 ms added. The processes are killed by PID whatever happens; their logs are printed on failure.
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
sys.path.insert(0, str(HERE.parent))
from bench_plan import best_time as best_of, load_tests, machine_note, med_p99, ms  # noqa: E402
from conftest import Procs, free_port  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, default=os.environ.get("REACH_HOME"),
                    help="the REACH_HOME whose CURRENT model the service loads (default $REACH_HOME)")
    ap.add_argument("--dataset", help="test dataset under --model (default: the largest packed test dataset)")
    ap.add_argument("--tests", type=int, default=300, help="plan requests (the first N held-out goals)")
    ap.add_argument("--warmup", type=int, default=10, help="untimed requests first (both paths)")
    ap.add_argument("--timeout", type=float, default=120.0, help="s to wait for the service to come up")
    a = ap.parse_args()
    if a.model is None:
        ap.error("--model HOME (or $REACH_HOME) is required")
    home = Path(a.model).resolve()

    import torch
    torch.set_num_threads(1)  # as services/planner does
    from reach.services.common import store
    from reach.services.common.zenoh_io import call, open_session, wait_alive
    from reach.services.planner.service import PLAN
    from reach.shared.wire import codec, keys
    from reach.shared import config
    from reach.shared.planning import goals
    from reach.shared.planning.reach_planner import ReachPlanner

    print(machine_note())
    m = store.load_model(home)
    base = config.load()
    rp = ReachPlanner(m, base.task.dt)
    conf = base.plan
    name, G, Q = load_tests(home, a.dataset, a.tests + a.warmup)
    ok = []
    for k in range(len(G)):
        try:
            rp.goal_of_target(G[k], conf)
            ok.append(k)
        except goals.Unreachable:
            pass
    print(f"model {m.version} ({m.n_neurons:,} neurons, {len(m.connected):,} connected); {len(ok)} reachable of the "
          f"first {len(G)} goals of {name} ({a.warmup} of them warm-up)")
    reqs = [(k, {"goal": {"target": G[k]}, "start": {"joints": Q[k]}}) for k in ok]

    tmp = Path(tempfile.mkdtemp(prefix="bench-plan-service-"))
    procs = Procs(tmp, free_port())
    procs.env["REACH_HOME"] = str(home)  # Procs points it at tmp/home
    procs.env["RERUN"] = "off"  # time planning, not rerun logging (Procs sets this too)
    failed = True
    try:
        procs.start("router", "reach.services.router")
        procs.start("planner", "reach.services.planner")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            t0 = time.perf_counter()
            wait_alive(s, [("planner", "0")], timeout=a.timeout)
            st = call(s, keys.PLANNER_STATUS, {}, timeout=a.timeout)  # loads the model
            print(f"router + planner on port {procs.port}: alive and model loaded after "
                  f"{time.perf_counter() - t0:.1f} s (service model {st['model']})")
            if st["model"] != m.version:
                raise SystemExit(f"the service loaded {st['model']}, this process {m.version}: CURRENT changed?")

            t_in, t_rt, t_srv, differ = [], [], [], 0
            parts: list[tuple[float, float]] = []  # (client encode, client decode) s per remote plan
            srv_parts = []  # (queued, request decode) s per remote plan (the reply's timing_ms)
            for i, (k, req) in enumerate(reqs):
                warm = i < a.warmup

                def local():
                    t = time.perf_counter()
                    p = rp.plan(conf, target=G[k], start_joints=Q[k])
                    return p, time.perf_counter() - t

                def remote():
                    # zenoh_io.call's steps, each timed: encode, the query to its first reply, decode
                    t = time.perf_counter()
                    payload = codec.encode(req)
                    t_enc = time.perf_counter()
                    raw = next(r for r in s.get(keys.PLANNER_PLAN, payload=payload, timeout=30.0)).ok.payload.to_bytes()
                    t_got = time.perf_counter()
                    out = codec.check_reply(codec.decode_raw(raw))
                    t_end = time.perf_counter()
                    parts.append((t_enc - t, t_end - t_got))
                    return out, t_end - t

                if i % 2:
                    (p, dl), (out, dr) = local(), remote()
                else:
                    (out, dr), (p, dl) = remote(), local()
                if warm:
                    continue
                t_in.append(dl)
                t_rt.append(dr)
                t_srv.append(out["timing_ms"]["total"] / 1e3)
                srv_parts.append((out["timing_ms"]["queued"] / 1e3, out["timing_ms"]["request_decode"] / 1e3))
                differ += not np.array_equal(np.asarray(out["neurons"]), p.neurons)
            t_in, t_rt, t_srv = np.array(t_in), np.array(t_rt), np.array(t_srv)
            c_enc, c_dec = np.array(parts[a.warmup:]).T
            s_queue, s_dec = np.array(srv_parts).T
            rest = t_rt - c_enc - c_dec - s_queue - s_dec - t_srv  # transport both ways, reply encode, handler glue

            # The codec alone on the last request and its reply.
            payload = codec.encode(req)
            reply = {k2: v for k2, v in out.items() if k2 != "v"}
            rbytes = codec.encode(reply)
            t_codec = (best_of(lambda: codec.encode(req)) + best_of(lambda: codec.decode(payload, PLAN))
                       + best_of(lambda: codec.encode(reply)) + best_of(lambda: codec.decode_raw(rbytes)))
            t_status = []
            for _ in range(100):
                t = time.perf_counter()
                call(s, keys.PLANNER_STATUS, {}, timeout=10.0)
                t_status.append(time.perf_counter() - t)
        n = t_in.size
        print(f"\n{n} plan requests (default mode; start joints given; paths identical in {n - differ}/{n}), "
              f"request {len(payload)} B, reply about {len(rbytes) / 1e3:.0f} kB:")
        print(f"  in process (ReachPlanner.plan here)      {med_p99(t_in)} ms")
        print(f"  inside the service (timing_ms.total)     {med_p99(t_srv)} ms")
        print(f"  round trip over Zenoh                    {med_p99(t_rt)} ms")
        print(f"  added = round trip - in process:         median {ms(np.median(t_rt) - np.median(t_in))} "
              f"p99 {ms(np.percentile(t_rt, 99) - np.percentile(t_in, 99))} ms (difference of the statistics)")
        print(f"  added per request = round trip - service {med_p99(t_rt - t_srv)} ms (Zenoh + codec + schema + queue)")
        print(f"  codec alone (req encode+schema decode, reply encode+decode, here) {ms(t_codec)} ms")
        print(f"  planner/status round trip (tiny message) {med_p99(np.array(t_status))} ms")
        print("  the added time per request, its parts (medians of each):")
        for label, x in (("client: request encode", c_enc), ("service: waiting for a worker (timing_ms.queued)", s_queue),
                         ("service: request decode + schema (timing_ms.request_decode)", s_dec),
                         ("client: reply decode", c_dec), ("the rest: Zenoh both ways, reply encode, handler outside the plan", rest)):
            print(f"    {label:68s} {med_p99(x)} ms")
        mp = lambda x: [ms(np.median(x)).strip(), ms(np.percentile(x, 99)).strip()]  # noqa: E731
        write_section("plan_service", table(["what", "median (ms)", "p99 (ms)"], [
            ["in process (`ReachPlanner.plan`, baseline)", *mp(t_in)],
            ["inside the service (timing_ms.total)", *mp(t_srv)],
            ["round trip over Zenoh", *mp(t_rt)],
            ["added per request (round trip - service): Zenoh, codec, schema, queue", *mp(t_rt - t_srv)],
            ["codec alone (request encode + decode, reply encode + decode)", ms(t_codec).strip(), ""],
            ["planner/status round trip (tiny message)", *mp(np.array(t_status))],
            ["of the added: client request encode", *mp(c_enc)],
            ["of the added: waiting for a worker (timing_ms.queued)", *mp(s_queue)],
            ["of the added: request decode + schema check in the service (timing_ms.request_decode)", *mp(s_dec)],
            ["of the added: client reply decode", *mp(c_dec)],
            ["of the added: the rest (Zenoh both ways, reply encode, the handler outside the plan)", *mp(rest)]]),
            dict(note=f"model {m.version} ({m.n_neurons:,} neurons), {n} plan requests, default mode, "
                      f"paths identical in {n - differ}/{n}."))
        failed = False
    finally:
        procs.stop_all()
        if failed:
            for nm in ("router", "planner"):
                p = tmp / f"{nm}.log"
                if p.exists():
                    print(f"--- {nm}.log (tail)\n" + "\n".join(p.read_text().splitlines()[-30:]), file=sys.stderr)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
