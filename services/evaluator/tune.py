"""``reach tune``: choose the parameters on the validation goals, never on the test goals (issue 10,
defect 3), by the fixed procedure of shared/evaluation/tuning.py, and record the choice.

What it chooses, on the eight-start setup of E3b..E6 (the default configuration: |A'| = 6,
phi = 3, lnr) learned from the training babbling (babble.seed):

- the default mode's plan.goal_radius, goal_seed_waves, start_group and smooth_sigma
  (tuning.PLAN_GRID), one at a time, each setting scored by the median end-effector distance
  (cm) of the planner's executed reaches over the validation goals (babble.validation_seed); a
  goal the planner cannot plan for scores as infinitely far;
- the corrective submovements' correct.k and budget (tuning.CORRECT_GRID), one at a time after
  the plan's choice (``--keep-plan``: on the configured plan settings, no plan grid), each scored
  by the mean end-effector distance (cm, to 1e-6: closer counts as a tie) after the corrections
  over the validation goals the planner planned for (the main move is executed once per goal;
  each setting corrects from where it ended);
- LWLR's k and bandwidth (inverse_models.choose_lwlr; the experiments choose them again per
  model, the same way).

It writes ``tune.json`` (choice, every trial, seeds) and prints the ``--set`` overrides that
apply the choice to an experiment run, e.g. ``reach --set plan.goal_radius=0.02 experiment all``.

    python -m reach.services.evaluator.tune [--quick] [--out runs/tune]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from reach.shared import config
from reach.shared.babbling import babble
from reach.shared.evaluation import inverse_models, metrics, tuning


def tune(backend, cfg: config.Config, starts: int = 8, train: int = 2400, validation: int = 100,
         grid: dict[str, tuple] | None = None, progress: Callable[[str], None] | None = None,
         correct_grid: dict[str, tuple] | None = None) -> dict[str, Any]:
    """Run the choice (module docstring) through ``backend`` (experiments.LocalBackend or
    ServiceBackend); returns the record written as tune.json."""
    grid = dict(tuning.PLAN_GRID if grid is None else grid)
    t0 = time.monotonic()
    name, train_ds = backend.dataset("train", train, starts, cfg.babble.seed)
    _, val = backend.dataset("test", validation, starts, cfg.babble.validation_seed)
    handle = backend.learn(cfg, name)
    q_starts = babble.start_poses(cfg, starts)

    def score(settings: dict[str, Any]) -> float:
        conf = dataclasses.replace(cfg.plan, mode="default", **settings)
        d = []
        for k in range(val.n_episodes):
            target, q0 = val.goal[k], q_starts[val.start_id[k]]
            p = backend.plan(handle, conf, target, q0)
            if "error" in p:
                d.append(np.inf)
                continue
            ex = backend.execute(p["commands"], p["commands"][0, :5])
            d.append(100 * metrics.end_effector_distance(target, ex["final_hand"]))
        s = float(np.median(d))
        if progress:
            progress(f"{settings} -> median {s:.3f} cm")
        return s

    base = {k: getattr(cfg.plan, k) for k in grid}
    plan = tuning.one_at_a_time(base, grid, score)
    correct = _tune_corrections(backend, handle, cfg, dataclasses.replace(cfg.plan, mode="default", **plan["choice"]),
                                val, q_starts, correct_grid, progress)
    lwlr = inverse_models.choose_lwlr(inverse_models.babbled_samples(train_ds), val.goal)
    lwlr_rec = dict(k=lwlr["k"], bandwidth=lwlr["bandwidth"], validation_median_cm=100 * lwlr["score_m"],
                    grid=[[k, b, 100 * s] for k, b, s in lwlr["grid"]])
    # LWLR needs no override: with eval.lwlr_choose the experiments choose it per model the same way
    sets = [f"plan.{k}={v}" for k, v in plan["choice"].items()] + [
        f"correct.{k}={v}" for k, v in correct["choice"].items()]
    version = handle.model.version if hasattr(handle, "model") else handle["version"]
    return dict(setup=dict(starts=starts, train=train, validation_goals=val.n_episodes, dataset=name, model=version),
                seeds=tuning.seed_roles(cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed),
                plan=dict(plan, score_unit="median end-effector distance, cm, validation goals", configured=base),
                correct=correct, lwlr=lwlr_rec, set=sets, seconds=round(time.monotonic() - t0, 1))


def _tune_corrections(backend, handle: Any, cfg: config.Config, plan_conf: config.PlanConf, val: Any,
                      q_starts: np.ndarray, grid: dict[str, tuple] | None,
                      progress: Callable[[str], None] | None) -> dict[str, Any]:
    """[correct]'s choice (module docstring); the record also gives each trial's median and share
    within 1 cm."""
    grid = dict(tuning.CORRECT_GRID if grid is None else grid)
    moves = []  # (target, final joints, final hand) of each planned, executed main move
    for k in range(val.n_episodes):
        target, q0 = val.goal[k], q_starts[val.start_id[k]]
        p = backend.plan(handle, plan_conf, target, q0)
        if "error" not in p:
            ex = backend.execute(p["commands"], p["commands"][0, :5])
            moves.append((target, ex["final_q"], ex["final_hand"]))
    corr = backend.corrector(handle, cfg)
    detail: dict[tuple, dict] = {}

    def score(settings: dict[str, Any]) -> float:
        c = corr.with_conf(dataclasses.replace(cfg.correct, **settings))
        d, n = [], []

        def execute(cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            e = backend.execute(cmd, cmd[0, :5])
            return e["final_q"], e["final_hand"]
        for target, q, hand in moves:
            tr = c.run(q, hand, target, execute)
            d.append(100 * float(tr.final_error_m))
            n.append(tr.n)
        d = np.asarray(d)
        detail[tuple(sorted(settings.items()))] = dict(median_cm=float(np.median(d)), within_1cm=float(np.mean(d <= 1)),
                                                       submovements=float(np.mean(n)))
        if progress:
            progress(f"correct {settings} -> mean {d.mean():.4f} cm, median {np.median(d):.4f}, "
                     f"{np.mean(d <= 1):.0%} within 1 cm, {np.mean(n):.1f} submovements")
        return round(float(d.mean()), 6)  # float noise between settings is no difference

    base = {k: getattr(cfg.correct, k) for k in grid}
    rec = tuning.one_at_a_time(base, grid, score)
    for t in rec["trials"]:
        t.update(detail[tuple(sorted(t["settings"].items()))])
    return dict(rec, score_unit="mean end-effector distance after the corrections, cm, validation goals",
                configured=base, goals=len(moves))


def run(cfg: config.Config, home: Path, out: Path, quick: bool, keep_plan: bool = False) -> dict[str, Any]:
    """tune() in this process (LocalBackend); writes out/tune.json and returns its record.
    keep_plan: no plan grid (the configured settings), the corrections chosen on them."""
    from reach.services.evaluator.experiments import LocalBackend
    sizes = dict(train=400, validation=16) if quick else dict(train=2400, validation=cfg.eval.validation_goals)
    grid = {k: (getattr(cfg.plan, k),) for k in tuning.PLAN_GRID} if keep_plan else None
    rec = tune(LocalBackend(cfg, home), cfg, grid=grid, progress=lambda m: print("tune:", m, flush=True), **sizes)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tune.json").write_text(json.dumps(rec, indent=1))
    return rec


def summary(rec: dict[str, Any], cfg: config.Config, out: Path) -> str:
    """The choice in three lines: what was chosen, how to apply it, where the record is."""
    return "\n".join([
        f"chosen on {rec['setup']['validation_goals']} validation goals (seed {cfg.babble.validation_seed}): "
        f"{rec['plan']['choice']} (median {rec['plan']['score']:.3f} cm; configured {rec['plan']['configured']}); "
        f"LWLR k={rec['lwlr']['k']}, bandwidth={rec['lwlr']['bandwidth']} m; corrections "
        f"{rec['correct']['choice']} (mean {rec['correct']['score']:.4f} cm; configured {rec['correct']['configured']})",
        "apply with: reach " + " ".join(f"--set {s}" for s in rec["set"]) + " experiment ...",
        f"record: {out / 'tune.json'}"])


def main(argv: list[str] | None = None) -> int:
    from reach.services.common.cli_args import add_config_args, load_config
    from reach.services.common.supervise import home_dir
    p = argparse.ArgumentParser(prog="reach tune", description=__doc__.split("\n\n")[0])
    add_config_args(p)
    p.add_argument("--quick", action="store_true", help="small sizes (400 training trajectories, 16 goals)")
    p.add_argument("--out", default=f"runs/tune-{time.strftime('%Y%m%d-%H%M%S')}")
    p.add_argument("--keep-plan", dest="keep_plan", action="store_true",
                   help="no plan grid: choose the corrections on the configured plan settings")
    args = p.parse_args(argv)
    cfg = load_config(args)
    print(summary(run(cfg, home_dir(cfg), Path(args.out), args.quick, args.keep_plan), cfg, Path(args.out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
