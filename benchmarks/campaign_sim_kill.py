"""Fault campaign (issue 15): sims SIGKILLed during one babbling run, 10 times at random moments.

    .venv/bin/python benchmarks/campaign_sim_kill.py [--kills 10] [--episodes 1000] [--seed 15]

Brings up a router, sims 0 and 1 and the babbler on a free loopback port, asks for one run of
--episodes episodes from the eight starts, and SIGKILLs a sim (alternately 0 and 1) each time the
run has announced a random number of episodes (--seed), bringing it back 1 s later as supervisord
would. Then checks: the run completed, every episode id once, and the dataset is the one a run
of the same seed makes alone in one process, array for array. Writes the section ``sim_kill``
of docs/benchmarks.md. The short version is tests/service/test_babbler.py (one kill).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from conftest import Procs, free_port  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.babbler.run import RunParams, run_local
    from reach.services.common.store import DatasetStore
    from reach.services.common.zenoh_io import call, open_session, wait_alive
    from reach.shared import config
    from reach.shared.wire import codec, keys
    tmp = Path(tempfile.mkdtemp(prefix="reach-sim-kill-"))
    procs = Procs(tmp, free_port())
    rng = np.random.default_rng(args.seed)
    # kill moments in the first 60 % of the run: the run goes on while each sim is down for 1 s, and a
    # kill drawn near the end comes after the run is over (with 300 episodes and moments drawn over the
    # whole run, 3 of the 10 kills did)
    at = sorted(rng.choice(np.arange(10, int(args.episodes * 0.6)), args.kills, replace=False).tolist())
    got: list[int] = []
    kills: list[tuple[int, str]] = []
    try:
        procs.start("router", "reach.services.router")
        for sim in ("0", "1"):
            procs.start(f"sim-{sim}", "reach.services.sim", "--id", sim)
        procs.start("babbler", "reach.services.babbler")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), ("sim", "1"), ("babbler", "0")], timeout=90)
            sub = s.declare_subscriber(keys.BABBLER_EPISODE,
                                       lambda m: got.append(int(codec.decode_raw(m.payload.to_bytes())["episode_id"])))

            def killer() -> None:
                for i, n in enumerate(at):
                    while len(got) < n:
                        time.sleep(0.005)
                    sim = str(i % 2)
                    name = next(k for k in procs.procs if k.startswith(f"sim-{sim}"))
                    procs.kill(name)  # SIGKILL, mid-episode most likely
                    kills.append((len(got), sim))
                    time.sleep(1.0)
                    procs.start(f"sim-{sim}-{i}", "reach.services.sim", "--id", sim)  # supervisord's restart

            t0 = time.monotonic()
            th = threading.Thread(target=killer, daemon=True)
            th.start()
            out = call(s, keys.BABBLER_RUN, {"episodes": args.episodes, "starts": 8, "seed": args.seed}, timeout=1800)
            seconds = time.monotonic() - t0
            th.join(timeout=60)
            sub.undeclare()
        retried = procs.log("babbler").count("requeued")
    finally:
        procs.stop_all()
    ds = DatasetStore(tmp / "home", out["dataset"]).load(verify=True)
    ref = DatasetStore(tmp / "ref", run_local(cfg, tmp / "ref", RunParams("train", args.episodes, 8, args.seed)).dataset).load()
    same = all(np.array_equal(v, ds.arrays()[k]) for k, v in ref.arrays().items())
    ids = ds.episode_id.tolist()
    lost = args.episodes - len(set(ids))
    dup = len(ids) - len(set(ids))
    during = sum(n < args.episodes for n, _ in kills)
    tab = table(["kills", "while the run went on", "episodes", "completed", "lost", "twice", "retried",
                 "dataset equal to the run alone", "s"],
                [[len(kills), during, args.episodes, "yes" if out["episodes"] == args.episodes else "no", lost, dup,
                  retried, "yes" if same else "no", f"{seconds:.0f}"]])
    print(tab)
    note = (f"Kills (episodes announced when each came, sim): {', '.join(f'{n} (sim {s})' for n, s in kills)}; each "
            f"sim back 1 s after its kill; kill moments drawn with seed {args.seed}.")
    if not args.no_write:
        write_section("sim_kill", tab, {"title": "sims killed during one babbling run (issue 15)", "note": note})
    return 0 if same and lost == 0 and dup == 0 and len(kills) == during == args.kills else 1


if __name__ == "__main__":
    sys.exit(main())
