"""Benchmark: babbling throughput (episodes per second) with 1, 2 and 4 sims over real Zenoh.

Run: .venv/bin/python benchmarks/bench_babble.py [--episodes 120]
Starts a router, N sim processes and a babbler on a free loopback port for each N, babbles the
eight-start configuration, and prints episodes/s beside the in-process baseline (one Sim object,
no Zenoh, same process) so that the ratio shows what the distribution costs.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from conftest import Procs, free_port  # noqa: E402
from reach.services.babbler.run import RunParams, run_local  # noqa: E402
from reach.services.common.zenoh_io import call, open_session, wait_alive  # noqa: E402
from reach.shared import config  # noqa: E402
from reach.shared.wire import keys  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=120)
    args = p.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-babble-"))
    try:
        cfg = config.load()
        t0 = time.monotonic()
        s = run_local(cfg, tmp / "local", RunParams("train", args.episodes, 8, 99))
        base = s.new / (time.monotonic() - t0)
        print(f"in-process, 1 Sim, no Zenoh: {base:6.1f} episodes/s (baseline)")
        rows = [["1 Sim in process, no Zenoh (baseline)", f"{base:.1f}", "1.00", ""]]
        for n in (1, 2, 4):
            procs = Procs(tmp / f"n{n}", free_port())
            (tmp / f"n{n}").mkdir()
            procs.start("router", "reach.services.router")
            cfg_n = config.load(None, procs.sets)
            try:
                for i in range(n):
                    procs.start(f"sim-{i}", "reach.services.sim", "--id", str(i))
                procs.start("babbler", "reach.services.babbler")
                with open_session(cfg_n, connect_timeout_ms=10000) as session:
                    wait_alive(session, [("sim", str(i)) for i in range(n)] + [("babbler", "0")], timeout=60)
                    out = call(session, keys.BABBLER_RUN, {"episodes": args.episodes, "starts": 8, "seed": 99},
                               timeout=600)
                print(f"{n} sim(s) over Zenoh:        {out['eps_per_s']:6.1f} episodes/s  "
                      f"(ratio to baseline {out['eps_per_s'] / base:4.2f}, {out['seconds']:.1f} s)")
                rows.append([f"{n} sim(s) over Zenoh", f"{out['eps_per_s']:.1f}", f"{out['eps_per_s'] / base:.2f}",
                             f"{out['seconds']:.1f}"])
            finally:
                procs.stop_all()
        print(f"machine: {os.cpu_count()} cores; mean episode length {s.manifest['n_samples'] / s.episodes * cfg.task.dt:.2f} s simulated")
        write_section("babble", table(["babbling, eight starts", "episodes/s", "ratio to baseline", "s"], rows),
                      dict(note=f"{args.episodes} episodes, mean episode length "
                                f"{s.manifest['n_samples'] / s.episodes * cfg.task.dt:.2f} s simulated."))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
