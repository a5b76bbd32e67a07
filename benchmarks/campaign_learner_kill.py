"""Fault campaign (issue 15): the learner SIGKILLed while it writes a model, 10 times.

    .venv/bin/python benchmarks/campaign_learner_kill.py [--kills 10]   (or: make campaign)

Brings up a router, the planner and the learner on a tiny stored model and its dataset (a free
loopback port), and each time: sends a train request, SIGKILLs the learner the moment the write's
temporary folder appears (tests/fault_learner.py), checks every stored model against its
manifest's checksum, that CURRENT names a whole one and that the planner serves a whole one, then
starts a new learner (as supervisord would) and checks it removed the leftovers. Last, a train
that is not interrupted must succeed. Writes the section ``learner_kill`` of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import fault_learner as F  # noqa: E402
from conftest import Procs, free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.common import store
    from reach.services.common.zenoh_io import call, open_session, wait_alive
    from reach.shared import config
    from reach.shared.wire import keys
    tmp = Path(tempfile.mkdtemp(prefix="reach-learner-kill-"))
    procs = Procs(tmp, free_port())
    home = procs.tmp / "home"
    shutil.copytree(make_tiny_models(tmp / "model-home").parent, home, dirs_exist_ok=True)
    kills, torn, left, served, cleared = [], 0, 0, 0, 0
    try:
        procs.start("router", "reach.services.router")
        procs.start("planner", "reach.services.planner")
        procs.start("learner", "reach.services.learner")
        with open_session(config.load(None, procs.sets), connect_timeout_ms=10000) as s:
            wait_alive(s, [("planner", "0"), ("learner", "0")], timeout=120)
            for i in range(args.kills):
                c = F.cycle(s, procs, home)
                k = c.kill
                kills.append(k)
                left += bool(k.partial)
                if c.torn:
                    print(c.torn)
                torn += c.torn is not None
                served += c.served
                cleared += c.cleared
                print(f"kill {i + 1}: {'mid-write' if k.hit else 'after the write'}, left {k.partial or 'nothing'}, "
                      f"CURRENT {k.current_before} -> {k.current_after}", flush=True)
            out = call(s, keys.LEARNER_TRAIN, F.TRAIN, timeout=600)
            final_ok = out["version"] in F.whole(home) and store.current_version(home) == out["version"]
    finally:
        procs.stop_all()
    n = len(kills)
    tab = table(["kills", "during the write", "left a temporary folder", "torn models stored",
                 "CURRENT and the planner on a whole model", "leftovers cleared by the next learner",
                 "next train succeeds"],
                [[n, sum(k.hit for k in kills), left, torn, f"{served}/{n}", f"{cleared}/{n}",
                  "yes" if final_ok else "no"]])
    print(tab)
    note = ("A kill 'during the write' came while models/.<version>.* existed (the folder a model is written "
            "into before its rename); the others came just after the rename. Each kill is SIGKILL, "
            "tests/fault_learner.py; checks: every stored model's arrays match its manifest's sha256 and load.")
    if not args.no_write:
        write_section("learner_kill", tab, {"title": "learner killed while writing a model (issue 15)", "note": note})
    return 0 if torn == 0 and served == n and cleared == n and final_ok else 1


if __name__ == "__main__":
    sys.exit(main())
