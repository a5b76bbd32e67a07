"""Fault campaign (issue 15): the disk full while an episode or a model is written.

    .venv/bin/python benchmarks/campaign_disk_full.py [--trials 8] [--size-mb 64] [--episodes 40]
        [--seed 15]   (or: make campaign)

Mounts a --size-mb MiB tmpfs as the data home (root or mount rights needed: otherwise it says
why and stops, exit 0, the section left as it was), copies a tiny model and its dataset there, brings up a router, sim 0,
the babbler, the learner and the planner on a free loopback port, and runs --trials rounds of
tests/fault_disk.py ``trial``: the disk filled to a random number of free bytes (--seed), a run
of --episodes episodes (a new seed each round) and a train, both of which must fail with a
clear ``disk_full`` error; every file stored before checked against its sha256, CURRENT and the
planner on the model before; space freed, the run resumed and the train done. Writes the
section ``disk_full`` of docs/benchmarks.md. The short version is tests/service/test_disk_full.py.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import fault_disk as D  # noqa: E402
from conftest import Procs, free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--size-mb", dest="size_mb", type=int, default=64)
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.babbler.run import RunParams, run_local
    from reach.services.common.store import DatasetStore
    from reach.services.common.zenoh_io import open_session, wait_alive
    from reach.shared import config
    t0 = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="reach-disk-full-"))
    rng = np.random.default_rng(args.seed)
    # free bytes left: from a few episodes' room to most of the run's (an episode is about 10 kB)
    leaves = rng.integers(50_000, 350_000, args.trials).tolist()
    trials: list[D.Trial] = []
    equal = 0
    try:
        with D.small_disk(tmp / "disk", args.size_mb) as disk:
            home = disk / "home"
            shutil.copytree(make_tiny_models(tmp / "model-home").parent, home)
            procs = Procs(tmp, free_port())
            procs.env["REACH_HOME"] = str(home)
            try:
                procs.start_core()
                cfg = config.load(None, procs.sets)
                with open_session(cfg, connect_timeout_ms=10000) as s:
                    wait_alive(s, [("sim", "0"), ("babbler", "0"), ("learner", "0"), ("planner", "0")], timeout=90)
                    for i, leave in enumerate(leaves):
                        run = {"episodes": args.episodes, "starts": 8, "seed": args.seed * 100 + i, "kind": "train"}
                        t = D.trial(s, disk, home, run, leave)
                        trials.append(t)
                        got = DatasetStore(home, t.resumed["dataset"]).load(verify=True)
                        alone = DatasetStore(tmp / f"alone-{i}", run_local(cfg, tmp / f"alone-{i}", RunParams(
                            "train", args.episodes, 8, run["seed"])).dataset).load()
                        equal += all(np.array_equal(got.arrays()[k], v) for k, v in alone.arrays().items())
                        print(f"trial {i + 1}: {leave} B free, {t.stored} episodes stored, babble "
                              f"{t.babble_error and t.babble_error.code}, train {t.train_error and t.train_error.code}, "
                              f"damaged {t.damaged}, kept {t.current_kept}")
                    alive = [n for n in ("sim-0", "babbler", "learner", "planner") if procs.procs[n].poll() is None]
            finally:
                procs.stop_all()
    except D.Unavailable as e:
        print(f"skipped (section left as it was): {e}", file=sys.stderr)
        return 0  # as a test skips: make campaign goes on
    n = len(trials)
    b_clear = sum(t.clear(t.babble_error, "no space left") for t in trials)
    t_clear = sum(t.clear(t.train_error, "models") for t in trials)
    mid = sum(0 < t.stored < args.episodes for t in trials)
    tab = table(["trials", "episode writes failed with disk_full", "model writes failed with disk_full",
                 "run stopped part-way (episodes stored, median)", "torn episodes", "files stored before: checked / damaged",
                 "CURRENT and the planner on the model before", "run resumed, dataset equal to the run alone",
                 "train succeeded after", "services alive"],
                [[n, f"{b_clear}/{n}", f"{t_clear}/{n}", f"{mid}/{n} ({np.median([t.stored for t in trials]):.0f})",
                  sum(t.torn_episodes for t in trials), f"{sum(t.checked for t in trials)} / {sum(len(t.damaged) for t in trials)}",
                  f"{sum(t.current_kept and t.planner_model == t.first for t in trials)}/{n}", f"{equal}/{n}",
                  f"{sum(t.trained is not None for t in trials)}/{n}", f"{len(alive)}/4"]])
    print(tab)
    ex = next((t for t in trials if t.babble_error), None), next((t for t in trials if t.train_error), None)
    note = (f"A {args.size_mb} MiB tmpfs as REACH_HOME; each trial a filler file left {min(leaves)}-{max(leaves)} bytes "
            f"free (drawn with seed {args.seed}), a run of {args.episodes} episodes then a train asked for, the files "
            f"checked (sha256 of every file stored before the trial, summed over the trials), the filler removed, the run asked for again and "
            f"the train again. The errors read: \"{ex[0].babble_error.message if ex[0] else '-'}\" and "
            f"\"{ex[1].train_error.message if ex[1] else '-'}\". {time.monotonic() - t0:.0f} s in all.")
    if not args.no_write:
        write_section("disk_full", tab, {"title": "disk full while an episode or a model is written (issue 15)",
                                         "note": note})
    ok = b_clear == t_clear == equal == n and all(not t.damaged and t.current_kept for t in trials) and len(alive) == 4
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
