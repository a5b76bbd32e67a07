"""The validation measurements behind plan.entry and weighted mode (issue 11), on the validation
seed only (babble.validation_seed): never on the test goals.

    .venv/bin/python benchmarks/measure_entry.py --home H [--version V] [--goals 200]

H: a REACH_HOME with the eight-start model (its CURRENT one, or --version) and room for the
validation sets it babbles (held-out, jittered and pushed starts of the validation seed, on the
arc). Per start set, the default planner with plan.entry = none and = nearest, each plan executed
in the sim: mean and median end distance (cm), plans without a path, entries made and their
largest joint change (rad). Then, on the on-arc validation goals from the babbled starts, how many
of weighted mode's plans differ from default mode's at kappa = 0, 1, 3, 10 and the mean synapse
weight along the paths. Prints markdown tables (docs/measurements/entry.md keeps a run's).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True)
    ap.add_argument("--version", default=None, help="model version (default: CURRENT)")
    ap.add_argument("--goals", type=int, default=200, help="validation goals per start set")
    a = ap.parse_args()
    from reach.services.common import store
    from reach.services.evaluator.backends import LocalBackend
    from reach.shared import config
    from reach.shared.evaluation import test_sets
    from reach.shared.planning.reach_planner import ReachPlanner

    cfg = config.load()
    seed = cfg.babble.validation_seed
    be = LocalBackend(cfg, a.home)
    m = store.load_model(a.home, a.version)
    rp = ReachPlanner(m, cfg.task.dt)
    print(f"model {m.version}, validation seed {seed}, {a.goals} goals per set\n")
    print("| start set | plan.entry | mean cm | median cm | no path | entries | largest entry rad |")
    print("|---|---|---|---|---|---|---|")
    for ts in (test_sets.HELD_OUT_STARTS, test_sets.JITTERED_STARTS, test_sets.PUSHED_STARTS):
        _, ds = be.dataset(ts.kind, a.goals, 8, seed)
        q0s = test_sets.episode_starts(cfg, ts, 8, ds)
        for entry in ("none", "nearest"):
            conf = dataclasses.replace(cfg.plan, entry=entry)
            d, no_path, moves = [], 0, []
            for k in range(ds.n_episodes):
                p = rp.plan(conf, target=ds.goal[k], start_joints=q0s[k])
                ex = be.execute(p.commands, p.commands[0, :5])
                d.append(100 * np.linalg.norm(ex["final_hand"] - ds.goal[k]))
                no_path += p.reason == "no_path"
                if p.entry_rad is not None:
                    moves.append(p.entry_rad)
            print(f"| {ts.label} | {entry} | {np.mean(d):.2f} | {np.median(d):.2f} | {no_path} | {len(moves)} | "
                  f"{max(moves) if moves else 0:.2f} |")
    _, on = be.dataset("test", min(a.goals, 100), 8, seed)
    q0s = test_sets.episode_starts(cfg, test_sets.ON_ARC, 8, on)
    B = rp.graph.B
    n = min(60, on.n_episodes)

    def mean_f(path: np.ndarray) -> float:
        return float(np.mean([B[path[i], path[i + 1]] for i in range(len(path) - 1)])) if len(path) > 1 else np.nan

    base = [rp.plan(cfg.plan, target=on.goal[k], start_joints=q0s[k]) for k in range(n)]
    print(f"\n{n} on-arc validation goals: weighted mode against default mode (mean F along default's paths "
          f"{np.nanmean([mean_f(p.neurons) for p in base]):.3f})\n")
    print("| kappa (plan.facility) | plans that differ | mean F along the path | mean path length |")
    print("|---|---|---|---|")
    for kappa in (0.0, 1.0, 3.0, 10.0):
        c = dataclasses.replace(cfg.plan, mode="weighted", facility=kappa)
        ps = [rp.plan(c, target=on.goal[k], start_joints=q0s[k]) for k in range(n)]
        differ = np.mean([not np.array_equal(x.neurons, y.neurons) for x, y in zip(base, ps)])
        print(f"| {kappa:g} | {100 * differ:.0f} % | {np.nanmean([mean_f(p.neurons) for p in ps]):.3f} | "
              f"{np.mean([len(p.neurons) for p in ps]):.1f} |")


if __name__ == "__main__":
    main()
