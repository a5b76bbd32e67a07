"""Benchmark: the sim's execute query over Zenoh on loopback vs the same execute in process.

Run: .venv/bin/python benchmarks/bench_sim_service.py [--n 200]
Prints the round trip (median, p99) of a 2 s reach (41 samples) through a router to a sim process,
beside Sim.execute of the same command in this process (the baseline): the difference is what
Zenoh, the codec and the service loop add.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "service"))  # test_sim_service

from conftest import Procs, free_port  # noqa: E402
from reach.services.common.zenoh_io import call, open_session, wait_alive  # noqa: E402
from reach.shared import config  # noqa: E402
from reach.shared.wire import keys  # noqa: E402
from reach.shared.body.sim import Sim  # noqa: E402
from test_sim_service import Q0, reach_cmd  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=200)
    args = p.parse_args()
    cmd = reach_cmd()
    cfg0 = config.load()
    sim = Sim(cfg0)
    local = []
    for _ in range(args.n):
        t = time.perf_counter()
        sim.execute(cmd, start=Q0)
        local.append(time.perf_counter() - t)
    procs = Procs(Path(tempfile.mkdtemp()), free_port())
    procs.start("router", "reach.services.router")
    cfg = config.load(None, procs.sets)
    try:
        procs.start("sim-0", "reach.services.sim", "--id", "0")
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0")], timeout=60)
            for _ in range(5):
                call(s, keys.sim(0, "execute"), {"cmd": cmd, "start": Q0})
            rt, fk = [], []
            for _ in range(args.n):
                t = time.perf_counter()
                call(s, keys.sim(0, "execute"), {"cmd": cmd, "start": Q0})
                rt.append(time.perf_counter() - t)
                t = time.perf_counter()
                call(s, keys.sim(0, "fk"), {"q": Q0})
                fk.append(time.perf_counter() - t)
    finally:
        procs.stop_all()
    ms = lambda v, q: 1e3 * float(np.percentile(v, q))
    sim_s = (len(cmd) - 1) * cfg0.task.dt + cfg0.robot.settle_s
    print(f"2 s reach + {cfg0.robot.settle_s} s settle ({len(cmd)} samples), {args.n} calls")
    print(f"in process  Sim.execute:   median {ms(local, 50):6.2f} ms  p99 {ms(local, 99):6.2f} ms (baseline, "
          f"{sim_s / np.median(local):.0f}x real time)")
    print(f"over Zenoh  execute query: median {ms(rt, 50):6.2f} ms  p99 {ms(rt, 99):6.2f} ms  "
          f"(+{ms(rt, 50) - ms(local, 50):.2f} ms median)")
    print(f"over Zenoh  fk query:      median {ms(fk, 50):6.2f} ms  p99 {ms(fk, 99):6.2f} ms")
    write_section("sim_service", table(["what", "median (ms)", "p99 (ms)"], [
        [f"`Sim.execute` in process, {(len(cmd) - 1) * cfg0.task.dt:g} s reach + {cfg0.robot.settle_s:g} s settle "
         f"({len(cmd)} samples), {args.n} calls (baseline)", f"{ms(local, 50):.2f}", f"{ms(local, 99):.2f}"],
        ["execute query over Zenoh", f"{ms(rt, 50):.2f} (+{ms(rt, 50) - ms(local, 50):.2f})", f"{ms(rt, 99):.2f}"],
        ["fk query over Zenoh", f"{ms(fk, 50):.2f}", f"{ms(fk, 99):.2f}"]]))


if __name__ == "__main__":
    main()
