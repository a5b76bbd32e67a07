"""Load campaign (issue 15): 8 concurrent babble clients on 2 sims.

    .venv/bin/python benchmarks/campaign_babble_clients.py [--clients 8] [--episodes 150] (or: make campaign)

Brings up a router, sims 0 and 1 and the babbler on a free loopback port; first one run alone
(seed 100: the lone run's wall time, the baseline), then --clients clients at once, each asking
for its own run of --episodes episodes from the eight starts (seeds 101..), from its own thread
(tests/babble_clients.py). Checks every run completed and that its dataset is the one a run of
its seed makes alone in one process, array for array (no episode of another run in it, none
missing or twice). Reports how the babbler scheduled them: each client's wall time (send to
reply), the time it waited before its run began (wall minus the run's own seconds) and the most
runs babbling at once. Writes the section ``babble_clients`` of docs/benchmarks.md. The short
version is tests/service/test_babbler.py (8 clients x 6 episodes).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import babble_clients as BC  # noqa: E402
from conftest import Procs, free_port  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--episodes", type=int, default=150)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.common.zenoh_io import open_session, wait_alive
    from reach.shared import config
    tmp = Path(tempfile.mkdtemp(prefix="reach-babble-clients-"))
    procs = Procs(tmp, free_port())
    seeds = list(range(101, 101 + args.clients))
    t_start = time.monotonic()
    try:
        procs.start("router", "reach.services.router")
        for sim in ("0", "1"):
            procs.start(f"sim-{sim}", "reach.services.sim", "--id", sim)
        procs.start("babbler", "reach.services.babbler")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), ("sim", "1"), ("babbler", "0")], timeout=90)
            lone = BC.run_clients(s, [100], args.episodes)[100]
            t0 = time.monotonic()
            runs = BC.run_clients(s, seeds, args.episodes, timeout=1800)
            wall = time.monotonic() - t0
        alive = all(procs.procs[n].poll() is None for n in ("sim-0", "sim-1", "babbler"))
    finally:
        procs.stop_all()
    done = [r for r in runs.values() if r.reply and r.reply["episodes"] == args.episodes]
    errors = [f"seed {r.seed}: {r.error}" for r in runs.values() if r.error]
    mixed = {r.seed: BC.differs_from_alone(cfg, tmp / "home", r, args.episodes, tmp / f"alone-{r.seed}") for r in done}
    equal = sum(not d for d in mixed.values())
    walls = np.array([r.wall_s for r in done])
    waits = np.array([r.waited_s for r in done])
    own = np.array([r.reply["seconds"] for r in done])
    order = [r.seed for r in sorted(done, key=lambda r: r.returned)]
    at_once = BC.most_at_once(done) if done else 0
    tab = table(["clients x episodes", "completed", "errors", "dataset equal to its run alone", "wall s (all)",
                 "client wall s (median / max)", "waited before its run s (median / max)", "run's own s (median)",
                 "lone run s", "runs babbling at once (max)"],
                [[f"{args.clients} x {args.episodes}", f"{len(done)}/{args.clients}", len(errors),
                  f"{equal}/{args.clients}", f"{wall:.1f}", f"{np.median(walls):.1f} / {walls.max():.1f}",
                  f"{np.median(waits):.1f} / {waits.max():.1f}", f"{np.median(own):.1f}", f"{lone.wall_s:.1f}",
                  at_once]])
    print(tab)
    note = (f"Seeds {seeds[0]}-{seeds[-1]}, all sent at the same moment, one Zenoh session; the lone run (seed 100) "
            f"just before, on the same services. The babbler serves its queries on one worker thread "
            f"(services/babbler/service.py, Service.workers = 1): the runs are served one after another, each on "
            f"both sims, the others queued (zenoh.queue_max 64, so none is answered busy); order served (seeds): "
            f"{', '.join(map(str, order))}. Runs at once comes from each run's interval [reply - its seconds, reply] "
            f"on this machine's clock, 50 ms slack. The issue asks that all complete with no episode mixed; it does "
            f"not ask for runs side by side (each run already drives both sims; runs side by side would share them, "
            f"not measured here). Services alive at the end: {'yes' if alive else 'no'}. "
            f"{'Errors: ' + '; '.join(errors) + '. ' if errors else ''}"
            f"{time.monotonic() - t_start:.0f} s in all.")
    if not args.no_write:
        write_section("babble_clients", tab, {"title": "8 concurrent babble clients on 2 sims (issue 15)", "note": note})
    return 0 if len(done) == args.clients and equal == args.clients and alive else 1


if __name__ == "__main__":
    sys.exit(main())
