"""Closed-loop benchmark (shared/planning/closed_loop.py): the paper's properties 3 and 4 on a learned model
against the MuJoCo sim, side by side with the open-loop plan.

    .venv/bin/python benchmarks/bench_closed_loop.py --home /tmp/rh/home            # CURRENT model, 40 pairs
    .venv/bin/python benchmarks/bench_closed_loop.py --home HOME --pairs 100 --replan
    .venv/bin/python benchmarks/bench_closed_loop.py --home HOME --set 'readout="latent"'  # an ablation
    .venv/bin/python benchmarks/bench_closed_loop.py --home HOME --stop-and-go      # Sim.execute's settle hold per step

Not collected by pytest. Protocol (docs/measurements/planning.md quotes its figures): --pairs
random (start pose, arc target) pairs, seed --seed; a pair needs the target >= 15 deg of arc from
its start, a second target >= 20 deg from the first and a second start pose other than the
first. Per pair:

  open     ReachPlanner.plan executed once in the sim;
  plain    the closed loop to the target;
  switch   the same, the goal switched to the second target half-way (half the plain run's steps);
  vanish   the goal removed half-way: moves and steps until the loop stops, hand travel after
           the removal, and the hand's drift over a further 1 s hold (the arm at rest?);
  push     the sim reset to the second start pose half-way;
  --replan the open-loop references: the plan executed for half its duration, then replanned
           once to the second target (open_switch), and a plan from the second start pose
           (open_push).

"within 2 cm" is the final hand distance to the current target after the arm has come to rest;
"arrived" is the loop's own status (the plan's "reached" for open).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from reach.services.common import store  # noqa: E402
from reach.shared.babbling import babble, task  # noqa: E402
from reach.shared import config  # noqa: E402
from reach.shared.planning import goals  # noqa: E402
from reach.shared.planning.closed_loop import ClosedLoopReacher, SimBody  # noqa: E402
from reach.shared.planning.reach_planner import ReachPlanner  # noqa: E402
from reach.shared.body.sim import Sim  # noqa: E402
from reach_pairs import draw_pairs  # noqa: E402
from results import table, write_section  # noqa: E402


TABLE: list[list[str]] = []  # the rows summary() prints, for docs/benchmarks.md


def summary(name: str, rows: list[dict], key: str = "d1") -> None:
    if not rows:
        return
    d = np.array([r[key] for r in rows], float)
    arrived = np.mean([r["status"] == "arrived" for r in rows])
    TABLE.append([name, f"{len(rows)}", f"{np.mean(d < 0.02):.2f}", f"{arrived:.2f}", f"{100 * d.mean():.2f}",
                  f"{100 * np.median(d):.2f}", f"{100 * np.percentile(d, 90):.2f}", f"{100 * d.max():.2f}"])
    print(f"{name:11s} n={len(rows):3d} within 2 cm {np.mean(d < 0.02):.2f}  arrived {arrived:.2f}  "
          f"cm: mean {100 * d.mean():.2f} median {100 * np.median(d):.2f} p90 {100 * np.percentile(d, 90):.2f} "
          f"max {100 * d.max():.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--home", required=True, help="REACH_HOME holding the model (its CURRENT version)")
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("--max-steps", type=int, default=300)
    ap.add_argument("--set", default="", help="ClosedLoopConf overrides, e.g. 'readout_k=1'")
    ap.add_argument("--stop-and-go", action="store_true", help="act = Sim.execute (its settle hold every step)")
    ap.add_argument("--replan", action="store_true", help="also the open-loop replanning references")
    args = ap.parse_args()

    cfg = config.load()
    model = store.load_model(Path(args.home))
    rp = ReachPlanner(model, cfg.task.dt)
    qs = babble.start_poses(cfg, 8)
    sim = Sim(cfg)
    body = SimBody(sim)
    act = (lambda cmd: sim.execute(cmd)) if args.stop_and_go else body.act
    kw = eval(f"dict({args.set})")  # noqa: S307 - a benchmark's own command line
    pairs = draw_pairs(cfg, rp, args.pairs, args.seed)
    R: dict[str, list[dict]] = {c: [] for c in ("open", "plain", "switch", "vanish", "push", "open_switch",
                                                "open_push")}
    t0 = time.perf_counter()
    step_s: list[float] = []
    for s0, g1, g2, s1 in pairs:
        p = rp.plan(cfg.plan, target=g1, start_joints=qs[s0])
        ex = sim.execute(p.commands, start=p.commands[0, :5])
        R["open"].append(dict(d1=np.linalg.norm(ex.final_hand - g1), status="arrived" if p.reached else p.reason,
                              moves=p.steps))
        if args.replan:
            h = len(p.commands) // 2
            sim.execute(p.commands[:h + 1], start=p.commands[0, :5])
            q_mid = sim.state().q
            p2 = rp.plan(cfg.plan, target=g2, start_joints=q_mid)
            ex2 = sim.execute(p2.commands, start=q_mid)
            R["open_switch"].append(dict(d2=np.linalg.norm(ex2.final_hand - g2),
                                         status="arrived" if p2.reached else p2.reason))
            p3 = rp.plan(cfg.plan, target=g1, start_joints=qs[s1])
            ex3 = sim.execute(p3.commands, start=qs[s1])
            R["open_push"].append(dict(d1=np.linalg.norm(ex3.final_hand - g1),
                                       status="arrived" if p3.reached else p3.reason))
        mid = 10**9
        for case in ("plain", "switch", "vanish", "push"):
            sim.reset(qs[s0])
            cl = ClosedLoopReacher(rp, cfg.plan, cfg.task.dt, cfg.loop, **kw)
            cl.set_target(g1)
            seen: dict = {}

            def on_step(k, c, case=case, mid=mid):
                if k == mid:
                    seen["hand"] = sim.state().hand.copy()
                    if case == "switch":
                        c.set_target(g2)
                    elif case == "vanish":
                        c.set_target(None)
                    elif case == "push":
                        sim.reset(qs[s1])

            ts = time.perf_counter()
            tr = cl.run(body.sense, act, args.max_steps, on_step, rest=body.rest)
            step_s.append((time.perf_counter() - ts) / max(1, len(tr.events)))
            st = sim.state()
            r = dict(d1=np.linalg.norm(st.hand - g1), d2=np.linalg.norm(st.hand - g2), status=tr.status,
                     moves=tr.moves, steps=len(tr.events), reloc=tr.relocalisations(),
                     reenter=sum(e.status == "reenter" for e in tr.events))
            if case == "vanish":
                after = [e for e in tr.events if e.step >= mid]
                r["moves_after"] = sum(e.next is not None for e in after)
                r["steps_after"] = len(after)
                r["travel"] = float(np.linalg.norm(st.hand - seen["hand"])) if "hand" in seen else 0.0
                sim.execute(np.tile(np.concatenate([st.q, np.zeros(5)]), (21, 1)))
                r["hold_drift"] = float(np.linalg.norm(sim.state().hand - st.hand))
            R[case].append(r)
            if case == "plain":
                mid = max(2, len(tr.events) // 2)
    wall = time.perf_counter() - t0

    print(f"model {model.version}: {model.n_neurons} neurons, {args.pairs} pairs, variant {kw or 'default'}"
          f"{', stop-and-go' if args.stop_and_go else ''}")
    summary("open", R["open"])
    summary("plain", R["plain"])
    summary("switch", R["switch"], "d2")
    sw = R["switch"]
    print(f"{'':11s} switch: nearer the new goal than the old {np.mean([r['d2'] < r['d1'] for r in sw]):.2f}, "
          f"d_old / d_new min {min(r['d1'] / max(r['d2'], 1e-9) for r in sw):.1f}")
    summary("push", R["push"])
    summary("open_switch", R["open_switch"], "d2")
    summary("open_push", R["open_push"])
    v = R["vanish"]
    print(f"vanish      moves after removal max {max(r['moves_after'] for r in v)} "
          f"(histogram {np.bincount([r['moves_after'] for r in v]).tolist()}), steps until stop max "
          f"{max(r['steps_after'] for r in v)}, hand travel after removal median {100 * np.median([r['travel'] for r in v]):.1f} "
          f"max {100 * max(r['travel'] for r in v):.1f} cm, 1 s hold drift max {1000 * max(r['hold_drift'] for r in v):.2f} mm")
    for c in ("plain", "switch", "push"):
        st = {k: sum(r["status"] == k for r in R[c]) for k in sorted({r["status"] for r in R[c]})}
        print(f"  {c:7s} status {st}, moves median {np.median([r['moves'] for r in R[c]]):.0f}, "
              f"relocalisations median {np.median([r['reloc'] for r in R[c]]):.0f} max {max(r['reloc'] for r in R[c])}, "
              f"re-entries {sum(r['reenter'] > 0 for r in R[c])}")
    print(f"open-loop moves median {np.median([r['moves'] for r in R['open']]):.0f}; closed-loop step "
          f"{1e3 * np.median(step_s):.1f} ms median (sense + read-out + competition + one sim step); {wall:.0f} s")
    write_section("closed_loop", table(["case", "n", "within 2 cm", "arrived", "mean (cm)", "median (cm)", "p90 (cm)",
                                        "max (cm)"], TABLE),
                  dict(note=f"model {model.version}: {model.n_neurons} neurons, {args.pairs} pairs, variant "
                            f"{kw or 'default'}{', stop-and-go' if args.stop_and_go else ''}; closed-loop step "
                            f"{1e3 * np.median(step_s):.1f} ms median; {wall:.0f} s."))


if __name__ == "__main__":
    main()
