"""What a hand-over costs when the other side has been idle (issue 14: where the time over Zenoh
and to a worker process goes).

A plan over the services crosses several hand-overs: the client's thread to Zenoh's, the router,
the service's Zenoh thread to its worker thread, and with ``planner.processes`` the service to a
worker process and back. Each wakes a thread that was blocked. On a virtual machine a core with
nothing to run halts (here KVM's ``haltpoll`` idle driver polls for ``guest_halt_poll_ns`` first,
then halts), and waking a halted core goes through the hypervisor. This measures a bare round
trip, a message there and back, after the caller has slept ``gap`` ms (the other side blocked
all the while, as a worker waits for its next plan):

    thread    two threads of this process, a queue each way
    process   a process started with spawn, a pipe each way (the transport of planner worker
              processes, branch plan-processes)
    zenoh     a Zenoh query to a peer service on its own port (measure_zenoh_hop.py's service,
              500 B out, 3 kB back), one at a time

The gaps take turns in rounds. Prints the median round trip per route and gap and writes section
wakeup of docs/benchmarks.md with the idle driver's settings. The helper processes are killed by
PID on every exit short of SIGKILL.

    .venv/bin/python benchmarks/measure_wakeup.py [--trips 400] [--rounds 5] [--gaps 0,0.05,0.2,1,5]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from results import table, write_section  # noqa: E402

def _echo_pipe(conn) -> None:
    while (m := conn.recv()) is not None:
        conn.send(m)


class ThreadEcho:
    def __init__(self) -> None:
        self.there: queue.SimpleQueue = queue.SimpleQueue()
        self.back: queue.SimpleQueue = queue.SimpleQueue()
        self.t = threading.Thread(target=self._run, daemon=True)
        self.t.start()

    def _run(self) -> None:
        while (m := self.there.get()) is not None:
            self.back.put(m)

    def trip(self) -> None:
        self.there.put(b"x" * 500)
        self.back.get()

    def close(self) -> None:
        self.there.put(None)


class ProcessEcho:
    def __init__(self) -> None:
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.p = ctx.Process(target=_echo_pipe, args=(child,), daemon=True)
        self.p.start()
        child.close()

    def trip(self) -> None:
        self.conn.send(b"x" * 500)
        self.conn.recv()

    def close(self) -> None:
        try:
            self.conn.send(None)
        finally:
            self.p.join(5)
            if self.p.is_alive():
                self.p.kill()
                self.p.join()


class ZenohEcho:
    """A query to measure_zenoh_hop.py's peer service on its own port (started here)."""

    def __init__(self, procs: list[subprocess.Popen]) -> None:
        from conftest import free_port
        from measure_zenoh_hop import KEY, Route, start
        pa, pb = free_port(), free_port()
        while pb == pa:
            pb = free_port()
        for role in ("router", "peer"):  # the peer connects to a router, as in measure_zenoh_hop
            start(role, pa, pb, procs)
        self.route = Route("direct", pb, f"{KEY}/peer")  # waits until the route answers

    def trip(self) -> None:
        r = self.route._one()
        if r is None or r.ok is None:
            raise SystemExit("a zenoh query got no reply")

    def close(self) -> None:
        self.route.s.close()


def idle_settings() -> str:
    """The machine's idle settings as this Linux reports them: a virtual machine or not, the
    cpuidle driver, haltpoll's guest_halt_poll_ns (what a KVM guest polls before it halts)."""
    def read(p: str) -> str:
        try:
            return Path(p).read_text().strip()
        except OSError:
            return "?"
    try:
        vm = "a virtual machine" if " hypervisor" in Path("/proc/cpuinfo").read_text() else "no hypervisor flag"
    except OSError:
        vm = "?"
    return (f"{vm}, cpuidle driver {read('/sys/devices/system/cpu/cpuidle/current_driver')}, guest_halt_poll_ns "
            f"{read('/sys/module/haltpoll/parameters/guest_halt_poll_ns')}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trips", type=int, default=400, help="round trips per route and gap, over all rounds")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--gaps", default="0,0.05,0.2,1,5", help="ms the caller sleeps before each round trip")
    a = ap.parse_args()
    gaps = [float(g) for g in a.gaps.split(",")]
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: sys.exit(1))
    procs: list[subprocess.Popen] = []
    routes: dict = {}
    times: dict[tuple[str, float], list[float]] = {}
    try:
        routes["thread"] = ThreadEcho()
        routes["process"] = ProcessEcho()  # in routes at once: closed (killed if need be) whatever follows
        routes["zenoh"] = ZenohEcho(procs)
        for r in routes.values():
            for _ in range(50):
                r.trip()
        per = max(1, a.trips // a.rounds)
        for k in range(a.rounds):
            for g in gaps[k % len(gaps):] + gaps[:k % len(gaps)]:
                for name, r in routes.items():
                    ts = times.setdefault((name, g), [])
                    for _ in range(per):
                        if g > 0:
                            time.sleep(g / 1e3)
                        t0 = time.perf_counter()
                        r.trip()
                        ts.append(time.perf_counter() - t0)
    finally:
        for r in routes.values():
            try:
                r.close()
            except Exception:
                pass
        for p in procs:
            p.kill()
            p.wait()
    rows = []
    for name in ("thread", "process", "zenoh"):
        med = [1e3 * float(np.median(times[(name, g)])) for g in gaps]
        p90 = [1e3 * float(np.percentile(times[(name, g)], 90)) for g in gaps]
        rows.append([name] + [f"{m:.3f} ({q:.3f})" for m, q in zip(med, p90)])
        print(f"{name}: " + ", ".join(f"gap {g:g} ms: {m:.3f} ms (p90 {q:.3f})" for g, m, q in zip(gaps, med, p90)),
              flush=True)
    settings = idle_settings()
    print(settings)
    write_section("wakeup", table(["round trip", *[f"after {g:g} ms idle" for g in gaps]], rows), dict(
        title="wakeup (issue 14: a hand-over after the other side has been idle)",
        note=(f"`benchmarks/measure_wakeup.py --trips {a.trips} --rounds {a.rounds} --gaps {a.gaps}`: ms, median "
              "(p90) of a round trip (500 B there; back the same, or 3 kB for zenoh) after the caller slept the "
              "gap, the other side blocked meanwhile; thread = two threads, a queue each way; process = a spawned "
              "process, a pipe each way (the planner worker processes' transport, branch plan-processes); zenoh = a query to a peer "
              f"service on its own port (measure_zenoh_hop.py's). {os.cpu_count()} cores; "
              f"{settings}.")))


if __name__ == "__main__":
    main()
