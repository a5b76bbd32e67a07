"""Fault campaign (issue 15): the router SIGKILLed and restarted during babbling and during planning.

    .venv/bin/python benchmarks/campaign_router_restart.py [--babble-restarts 5] [--plan-restarts 5]
        [--episodes 600] [--down 2] [--seed 15]   (or: make campaign)

Brings up a router, sims 0 and 1, the babbler and the planner (a tiny model stored first) on a
free loopback port. One babbling run of --episodes episodes from the eight starts, the router
SIGKILLed each time a random number of its episodes (--seed) is on disk and started again --down
seconds later; then a client plans without pause and the router is restarted under it
--plan-restarts times (tests/fault_router.py). After each restart: seconds until each service's
liveliness token is back (a fresh session looks), until the planning client's own session has
a plan again, and 10 plans checked against the plan before. At the end: the run completed, every
episode once, its dataset equal to the one a run of its seed makes alone in one process. Writes
the section ``router_restart`` of docs/benchmarks.md. The short version is
tests/service/test_router_restart.py (one restart each).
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
import fault_router as R  # noqa: E402
from conftest import Procs, free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def med_max(xs: list[float]) -> str:
    return f"{np.median(xs):.2f} / {max(xs):.2f}" if xs else "-"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--babble-restarts", dest="babble_restarts", type=int, default=5)
    ap.add_argument("--plan-restarts", dest="plan_restarts", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=600)
    ap.add_argument("--down", type=float, default=2.0, help="seconds without a router each time")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    from reach.services.babbler.run import RunParams, run_local
    from reach.services.common.store import DatasetStore
    from reach.services.common.zenoh_io import call, open_session, wait_alive
    from reach.shared import config
    from reach.shared.wire import keys
    t_all = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="reach-router-restart-"))
    procs = Procs(tmp, free_port())
    home = tmp / "home"
    shutil.copytree(make_tiny_models(tmp / "model-home"), home / "models")
    run = {"episodes": args.episodes, "starts": 8, "seed": args.seed, "kind": "train"}
    rng = np.random.default_rng(args.seed)
    # restarts in the first 60 % of the run: each costs seconds, the run must still be going on
    at = sorted(rng.choice(np.arange(10, int(args.episodes * 0.6)), args.babble_restarts, replace=False).tolist())
    plans: list[R.Plan] = []
    try:
        procs.start("router", "reach.services.router")
        for sim in ("0", "1"):
            procs.start(f"sim-{sim}", "reach.services.sim", "--id", sim)
        procs.start("babbler", "reach.services.babbler")
        procs.start("planner", "reach.services.planner")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=-1) as s:  # the campaign's client reconnects too
            wait_alive(s, R.SERVICES, timeout=90)
            want = call(s, keys.PLANNER_PLAN, R.PLAN, timeout=30)["neurons"].tolist()
            t0 = time.monotonic()
            b = R.babble_through(procs, cfg, s, home, run, at, down_s=args.down)
            babble_s = time.monotonic() - t0
            for i in range(args.plan_restarts):
                plans.append(R.plan_through(procs, cfg, s, want, down_s=args.down, checks=10))
                p = plans[-1]
                print(f"plan restart {i + 1}: back {p.reconnect_s}, plan {p.answered_s:.2f} s, {p.in_flight}, "
                      f"{p.correct_after}/10 correct")
        alive = [n for n in ("sim-0", "sim-1", "babbler", "planner") if procs.procs[n].poll() is None]
    finally:
        procs.stop_all()
    ds = DatasetStore(home, b.out["dataset"]).load(verify=True)
    ref = DatasetStore(tmp / "ref", run_local(cfg, tmp / "ref", RunParams("train", args.episodes, 8, args.seed)).dataset).load()
    same = all(np.array_equal(v, ds.arrays()[k]) for k, v in ref.arrays().items())
    ids = ds.episode_id.tolist()
    lost, dup = args.episodes - len(set(ids)), len(ids) - len(set(ids))
    mid_run = sum(n < args.episodes for n in b.stored_at)

    def per(restarts, backs) -> list:
        return [med_max([r.listening_s for r in restarts]), med_max([r.observer_s for r in restarts]),
                *[med_max([bk[w] for bk in backs]) for w in R.SERVICES]]
    back = table(["router restarted", "times", "new router accepts TCP, s", "a fresh client session open, s",
                  *[f"{svc}/{i} token back, s" for svc, i in R.SERVICES]],
                 [["during babbling", len(b.restarts), *per(b.restarts, b.reconnect_s)],
                  ["during planning", len(plans), *per([p.restart for p in plans], [p.reconnect_s for p in plans])]])
    bab = table(["episodes", "restarts while the run went on", "completed", "lost", "twice", "retried",
                 "dataset equal to the run alone", "s"],
                [[args.episodes, f"{mid_run}/{len(b.restarts)}", "yes" if b.out["episodes"] == args.episodes else "no",
                  lost, dup, b.out["retried"], "yes" if same else "no", f"{babble_s:.0f}"]])
    fl = {k: sum(p.in_flight[k] for p in plans) for k in ("ok", "wrong", "error", "no reply")}
    good = sum(p.correct_after for p in plans)
    pl = table(["restarts", "the planning client's plans: same / wrong / error / no reply",
                "its session plans again after, s (median / max)", "plans after each restart equal to the one before"],
               [[len(plans), f"{fl['ok']} / {fl['wrong']} / {fl['error']} / {fl['no reply']}",
                 med_max([p.answered_s for p in plans]), f"{good}/{10 * len(plans)}"]])
    print(back, bab, pl, sep="\n\n")
    tokens = [t for bk in [*b.reconnect_s, *(p.reconnect_s for p in plans)] for w in R.SERVICES
              if isinstance(t := bk[w], (int, float)) and np.isfinite(t)] or [float("nan")]
    note = (f"Seconds from the new router's start (median / max over the restarts); each time the router was "
            f"SIGKILLed and down {args.down:g} s. A token is counted at the first look of a fresh session (every 20 ms "
            f"plus a 0.3 s liveliness query) that sees it. The services' sessions are zenoh clients that retry their "
            f"router on zenoh's own schedule (deploy/zenoh-client.json5 sets none): every service's token came back "
            f"{min(tokens):.2f}-{max(tokens):.2f} s after the new router started. Restarts during babbling came with "
            f"{', '.join(map(str, b.stored_at))} of {args.episodes} episodes on disk (drawn with seed {args.seed}); the "
            f"client's first request died with the router, the run went on in the babbler and the same request "
            f"afterwards returned it. The planning client's no-reply count is its queries while no router was there "
            f"(each retried after 0.1 s). Services alive at the end: {', '.join(alive)}. "
            f"{time.monotonic() - t_all:.0f} s in all.")
    if not args.no_write:
        write_section("router_restart", back + "\n\n" + bab + "\n\n" + pl,
                      {"title": "router killed and restarted during babbling and planning (issue 15)", "note": note})
    ok = same and lost == 0 and dup == 0 and fl["wrong"] == 0 and good == 10 * len(plans) and len(alive) == 4
    return 0 if ok and mid_run == len(b.restarts) else 1


if __name__ == "__main__":
    sys.exit(main())
