"""Fault campaign (issue 15): the planner SIGKILLed mid-query under supervisord, 10 times.

    .venv/bin/python benchmarks/campaign_kill.py [--kills 10]   (or: make campaign)

Brings up a router, sim 0 and the planner (a tiny model stored first) under a real supervisord
on a free loopback port, and each time: sends 24 plan-and-execute requests, SIGKILLs the planner
while they are in flight (tests/fault_planner.py), and counts how the clients' queries ended (a
reply, an error, none) and how long after the kill the last one returned (their deadline is
20 s), then the seconds until supervisord's new planner answers a plan, and whether that plan is
the one answered before. Writes the section ``planner_kill`` of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import fault_planner as K  # noqa: E402
from conftest import free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.common import supervise
    from reach.services.common.zenoh_io import call, open_session
    from reach.shared import config
    from reach.shared.wire import keys
    tmp = Path(tempfile.mkdtemp(prefix="reach-kill-"))
    home = tmp / "home"
    shutil.copytree(make_tiny_models(tmp / "model-home"), home / "models")
    os.environ.update(REACH_HOME=str(home), RERUN="off")
    cfg = config.load(None, [f"zenoh.router=tcp/127.0.0.1:{free_port()}"])
    rows = []
    try:
        supervise.up(cfg, sims=1, services=("planner",), wait=90)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            want = call(s, keys.PLANNER_PLAN, K.PLAN, timeout=30)["neurons"].tolist()
            for i in range(args.kills):
                k = K.kill_mid_query(s, home)
                seconds, after = K.recover(s, home, k.old_pid)
                same = after["neurons"].tolist() == want
                rows.append((k, seconds, same))
                print(f"kill {i + 1}: {k.answered} answered, {k.errors} errors, {k.unanswered} unanswered, last back "
                      f"{k.returned_s:.2f} s after the kill; new planner answered after {seconds:.2f} s, same plan {same}")
    finally:
        supervise.down(cfg)
    rec = np.array([r[1] for r in rows])
    back = np.array([r[0].returned_s for r in rows])
    tab = table(["kills", "queries in flight", "ended: reply / error / none", "hung past the 20 s deadline",
                 "last query back after the kill, s (max)", "new planner answers after, s (median / max)",
                 "same plan afterwards"],
                [[len(rows), sum(24 - r[0].answered for r in rows),
                  f"{sum(r[0].answered for r in rows)} / {sum(r[0].errors for r in rows)} / "
                  f"{sum(r[0].unanswered for r in rows)}", sum(r[0].returned_s >= K.DEADLINE_S for r in rows),
                  f"{back.max():.2f}", f"{np.median(rec):.2f} / {rec.max():.2f}",
                  f"{sum(r[2] for r in rows)}/{len(rows)}"]])
    note = ("supervisord: autorestart, startsecs=1 (deploy/supervisord.conf via services/common/supervise.py). The "
            "recovery time includes the new process's start (imports, the model load) and its liveliness "
            "token (not broken down here).")
    if not args.no_write:
        write_section("planner_kill", tab, {"title": "planner killed mid-query (issue 15)", "note": note})
    return 0 if rows and all(r[2] for r in rows) and back.max() < K.DEADLINE_S else 1


if __name__ == "__main__":
    sys.exit(main())
