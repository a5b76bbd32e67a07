"""Several-hosts campaign (issue 15): babbling runs across two network-namespace hosts, the link
between them down for 2 s in each.

    .venv/bin/python benchmarks/campaign_two_hosts.py [--runs 5] [--episodes 200] [--down 2] [--seed 15]
        (or: make campaign)

Makes two network namespaces joined by a veth pair (root and iproute2 needed: otherwise it says
why and stops, exit 0, the section left as it was), one router in each connected as deploy/zenoh-cluster.json5 says, sims 0
and 1 on host B and the babbler on host A (tests/two_hosts.py); then --runs times: a client on
host A asks for a run of --episodes episodes (seed 70 + k), the link is taken down for --down s
once a random number of its episodes (--seed) is on disk, and the run's outcome is checked: completed, every episode once, the dataset
equal to the one a run of its seed makes alone in one process. Writes the section ``two_hosts``
of docs/benchmarks.md. The short version is tests/service/test_two_hosts.py.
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
import two_hosts as T  # noqa: E402
from conftest import Procs  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--down", type=float, default=2.0, help="seconds the link is down in each run")
    ap.add_argument("--seed", type=int, default=15, help="draws when the link goes down in each run")
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.babbler.run import RunParams, run_local
    from reach.services.common.store import DatasetStore
    from reach.shared import config
    t0 = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="reach-two-hosts-"))
    cfg = config.load(None, [])
    rows, ok = [], True
    # the link goes down in the first 60 % of each run: the run must still be going on
    at = np.random.default_rng(args.seed).integers(5, int(args.episodes * 0.6), args.runs).tolist()
    try:
        with T.hosts() as h:
            procs = Procs(tmp, T.PORT)
            try:
                c = T.Cluster(procs, h)
                c.start()
                for k in range(args.runs):
                    run = {"episodes": args.episodes, "starts": 8, "seed": 70 + k, "kind": "train"}
                    o = c.run_with_link_down(run, down_s=args.down, after=at[k])
                    if o.reply is None:
                        rows.append([k + 1, run["seed"], o.stored_when_down, "no", "-", "-", "-", "no", f"{o.wall_s:.1f}"])
                        print(f"run {k + 1} failed: {o.err}", file=sys.stderr)
                        ok = False
                        continue
                    ds = DatasetStore(tmp / "home", o.reply["dataset"]).load(verify=True)
                    alone = DatasetStore(tmp / f"alone-{k}", run_local(cfg, tmp / f"alone-{k}", RunParams(
                        "train", args.episodes, 8, run["seed"])).dataset).load()
                    same = all(np.array_equal(ds.arrays()[key], v) for key, v in alone.arrays().items())
                    ids = ds.episode_id.tolist()
                    lost, dup = args.episodes - len(set(ids)), len(ids) - len(set(ids))
                    mid = o.stored_when_down < args.episodes
                    ok &= same and lost == 0 and dup == 0 and mid and o.reply["episodes"] == args.episodes
                    rows.append([k + 1, run["seed"], o.stored_when_down, "yes" if o.reply["episodes"] == args.episodes
                                 else "no", lost, dup, o.reply["retried"], "yes" if same else "no", f"{o.wall_s:.1f}"])
                    print(rows[-1])
                alive = [n for n in ("router-a", "router-b", "sim-0", "sim-1", "babbler") if procs.procs[n].poll() is None]
            finally:
                procs.stop_all()
    except T.Unavailable as e:
        print(f"skipped (section left as it was): {e}", file=sys.stderr)
        return 0  # as a test skips: make campaign goes on
    tab = table(["run", "seed", "episodes stored when the link went down", "completed", "lost", "twice", "retried",
                 "dataset equal to the run alone", "client wall s"], rows)
    done = sum(r[3] == "yes" for r in rows)
    total = table(["runs", "completed", "episodes lost", "episodes twice", "episodes retried", "datasets equal"],
                  [[len(rows), f"{done}/{len(rows)}", sum(r[4] for r in rows if r[4] != "-"),
                    sum(r[5] for r in rows if r[5] != "-"), sum(r[6] for r in rows if r[6] != "-"),
                    f"{sum(r[7] == 'yes' for r in rows)}/{len(rows)}"]])
    print(tab, total, sep="\n\n")
    note = (f"Two network namespaces joined by a veth pair (10.231.x.1 / .2, addresses only inside them), a router in "
            f"each from deploy/zenoh-cluster.json5 (port {T.PORT}), sims 0 and 1 on host B, the babbler and the client on "
            f"host A; in each run the link set down on host A's side for {args.down:g} s once the run had stored a number "
            f"of episodes drawn with seed {args.seed}, {args.episodes} episodes from the eight starts. Processes alive at the end: "
            f"{', '.join(alive)}. {time.monotonic() - t0:.0f} s in all.")
    if not args.no_write:
        write_section("two_hosts", tab + "\n\n" + total,
                      {"title": "babbling across two hosts, the link down 2 s per run (issue 15)", "note": note})
    return 0 if ok and len(alive) == 5 else 1


if __name__ == "__main__":
    sys.exit(main())
