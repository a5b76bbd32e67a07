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
  model, the same way);
- with ``--obstacles`` instead: the obstacle experiment's plan.hand_clearance (m,
  tuning.CLEARANCE_GRID) on E8's model, scenes and pair selection over on-arc validation goals
  (1200 of babble.validation_seed, the first 60 pairs per scene), scored by the share of reaches
  that succeed: the plan reached its goal group, the executed reach had no arm-obstacle contact
  and ended within 2 cm (tune_obstacles).

It writes ``tune.json`` (choice, every trial, seeds) and prints the ``--set`` overrides that
apply the choice to an experiment run, e.g. ``reach --set plan.goal_radius=0.02 experiment all``.

    python -m reach.services.evaluator.tune [--quick] [--keep-plan | --obstacles] [--out runs/tune]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from reach.shared import config
from reach.shared.babbling import babble
from reach.shared.evaluation import inverse_models, metrics, tuning


def tune(backend, cfg: config.Config, starts: int = 8, train: int = 2400, validation: int = 100,
         grid: dict[str, tuple] | None = None, progress: Callable[[str], None] | None = None,
         correct_grid: dict[str, tuple] | None = None) -> dict[str, Any]:
    """Run the choice (module docstring) through ``backend`` (backends.LocalBackend or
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


def tune_obstacles(backend, cfg: config.Config, starts: int = 8, train: int = 2400, validation: int = 1200,
                   reaches: int = 60, grid: tuple[float, ...] | None = None,
                   progress: Callable[[str], None] | None = None, method: str = "planner",
                   error_grid: tuple[tuple[float, ...], ...] | None = None,
                   seeds: Sequence[int] | None = None) -> dict[str, Any]:
    """Choose the obstacle experiment's plan.hand_clearance (m), its clearance ladder and its
    plan.error_ladder on the validation goals (issue 13), for its learned planner ``method``
    (obstacles.PLANNERS: planner, or planner-arm on a model learned with ae.vision = arm).

    The model is E8's (the method's settings except the clearance) learned from the training
    babbling (babble.seed); the reaches are E8's own pairs (obstacles.reach_pairs: start and
    goal on opposite sides of the scene, the arm clear of it at the start) of an on-arc goal set
    of ``validation`` goals of babble.validation_seed from the ``starts`` babbled starts, the
    first ``reaches`` per scene of E8's five scenes. Every clearance of ``grid`` (default
    tuning.CLEARANCE_GRID) plans every reach with the scene's obstacles inhibited and executes it
    in the sim with the scene. A reach is a success when the plan reached its goal group AND the
    executed reach had no arm-obstacle contact AND it ended within tuning.SUCCESS_END_M (2 cm) of
    the goal; the choice is the highest share of successes over all scenes pooled, ties to the
    smaller clearance (tuning.clearance_choice); then the clearance ladder (plan.clearance_ladder,
    tried largest first, falling back on a plan that does not reach) with the most successes, from
    the same reaches (tuning.ladder_choice). Last, with that ladder, each error ladder of
    ``error_grid`` (default tuning.ERROR_GRID; () skips it) plans every reach again as E8 does
    (the entry move included) and executes it: the choice is the one that collides least among
    those within tuning.SUCCESS_SLACK of the most successes (tuning.error_choice). ``set`` applies
    the ladder and the error ladder. No test goal is looked at. ``seeds``: babbling seeds (None:
    babble.seed alone); with several, one model per seed's training babbling, every stage's reaches
    of every model pooled before each choice (a choice that holds across the models the learning
    may give, not one model's: docs/measurements/reruns.md). Returns the record (choices,
    per-clearance and per-scene trials, every reach with its seed, seeds)."""
    from reach.services.evaluator import obstacles
    from reach.services.evaluator.experiments import experiments
    from reach.shared.body.collision import CollisionChecker
    from reach.shared.evaluation import obstacle_scenes, test_sets
    grid = tuple(tuning.CLEARANCE_GRID if grid is None else grid)
    t0 = time.monotonic()
    fixed = [f for f in obstacles.planner_settings(experiments()["E8"], method)
             if not f.startswith(("plan.hand_clearance=", "plan.clearance_ladder=", "plan.error_ladder="))]
    mcfg = config.override(cfg, fixed)
    seed_list = [int(s) for s in seeds] if seeds else [int(cfg.babble.seed)]
    names = {s: backend.dataset("train", train, starts, s)[0] for s in seed_list}
    val_name, val = backend.dataset(test_sets.ON_ARC.kind, validation, starts, cfg.babble.validation_seed)
    handles = {s: backend.learn(mcfg, names[s]) for s in seed_list}
    q_starts = babble.start_poses(cfg, starts)
    records: list[dict] = []
    scene_pairs = []
    for spec in obstacle_scenes.SCENES:
        scene = spec.scene(cfg)
        pairs = obstacles.reach_pairs(cfg, spec, CollisionChecker(cfg.robot, scene), val, q_starts, starts, reaches)
        scene_pairs.append((spec, scene, pairs))
        for c in grid:
            # entry none: ReachPlanner.plan tries every rung of a ladder without the entry move
            # first, so these records are what that first pass returns (tuning.ladder_outcome)
            conf = dataclasses.replace(mcfg.plan, hand_clearance=float(c), entry="none")
            for s, handle in handles.items():
                for pair, k in enumerate(pairs):
                    records.append(_obstacle_reach(backend, handle, conf, scene, val.goal[k], q_starts[val.start_id[k]],
                                                   dict(scene=spec.name, clearance=float(c), pair=pair, test=int(k),
                                                        seed=s)))
            if progress:
                rs = [r for r in records if r["scene"] == spec.name and r["clearance"] == float(c)]
                progress(f"obstacles {spec.name} clearance {c:g} m: {len(rs)} reaches, "
                         f"{np.mean([tuning.obstacle_success(r) for r in rs]):.0%} success" if rs else
                         f"obstacles {spec.name}: no pairs")
    choice = tuning.clearance_choice(records)
    ladder = tuning.ladder_choice(records, grid)
    per_scene = [dict(scene=s.name, **t) for s in obstacle_scenes.SCENES
                 for t in tuning.clearance_choice([r for r in records if r["scene"] == s.name])["trials"]
                 if any(r["scene"] == s.name for r in records)]
    errors = error_ladders(backend, handles, mcfg.plan, ladder["choice"], scene_pairs, val, q_starts,
                           tuning.ERROR_GRID if error_grid is None else error_grid, progress)
    settings = tuning.ladder_settings(ladder["choice"])
    if errors is not None:
        settings.append(tuning.error_settings(errors["choice"]))
    versions = [h.model.version if hasattr(h, "model") else h["version"] for h in handles.values()]
    several = {} if len(seed_list) == 1 else dict(babble_seeds=seed_list, datasets=list(names.values()),
                                                   models=versions)
    return dict(setup=dict(method=method, starts=starts, train=train, dataset=names[seed_list[0]],
                           validation_set=val_name, validation_goals=val.n_episodes, reaches_per_scene=reaches,
                           model=versions[0], fixed=fixed, scenes=[s.name for s in obstacle_scenes.SCENES], **several),
                seeds=tuning.seed_roles(cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed),
                clearance=dict(choice, grid=list(grid), per_scene=per_scene, configured=cfg.plan.hand_clearance,
                               score_unit="share of validation reaches that succeed (0..1)"),
                ladder=dict(ladder, trials=sorted(ladder["trials"], key=lambda t: -t["success"])[:20],
                            score_unit="share of validation reaches that succeed (0..1)"),
                **({} if errors is None else {"error_ladder": errors}),
                reaches=records, set=settings, seconds=round(time.monotonic() - t0, 1))


def error_ladders(backend, handles: dict[int, Any], plan: config.PlanConf, ladder: list[float], scene_pairs: list,
                  val: Any, q_starts: np.ndarray, grid: tuple[tuple[float, ...], ...],
                  progress: Callable[[str], None] | None = None) -> dict[str, Any] | None:
    """tune_obstacles' last stage: every error ladder of ``grid`` with the chosen clearance
    ``ladder`` (descending, m) on every (spec, scene, pairs) of ``scene_pairs``, planned as E8
    plans (plan.entry as configured) on the model of every babbling seed of ``handles`` ({seed:
    planner}) and executed; tuning.error_choice of them all, with its reaches (None for an empty
    grid)."""
    if not grid:
        return None
    recs: list[dict] = []
    for cand in grid:
        conf = dataclasses.replace(plan, hand_clearance=float(ladder[-1]),
                                   clearance_ladder=tuple(float(c) for c in ladder[:-1]),
                                   error_ladder=tuple(float(k) for k in cand))
        for spec, scene, pairs in scene_pairs:
            for s, handle in handles.items():
                for pair, k in enumerate(pairs):
                    recs.append(_obstacle_reach(backend, handle, conf, scene, val.goal[k], q_starts[val.start_id[k]],
                                                dict(scene=spec.name, error_ladder=list(cand), pair=pair, test=int(k),
                                                     seed=s)))
        if progress:
            t = tuning.error_choice([r for r in recs if r["error_ladder"] == list(cand)])["trials"][0]
            progress(f"obstacles error ladder {list(cand)}: {t['n']} reaches, {t['success']:.1%} success, "
                     f"{t['collided'] or 0:.1%} of the executed collided")
    out = tuning.error_choice(recs)
    first = next(iter(handles.values()))
    err = getattr(getattr(first, "model", None), "body_error", None)  # in process: the (first) model's own errors
    spread = {} if err is None else dict(body_error_cm={q: round(100 * float(np.percentile(err, p)), 3)
                                                         for q, p in (("median", 50), ("p90", 90), ("p99", 99))})
    return dict(out, ladder=list(ladder), reaches=recs, **spread,
                score_unit="share of validation reaches that succeed (0..1)")


def _obstacle_reach(backend, handle: Any, conf: config.PlanConf, scene: Any, target: np.ndarray, q0: np.ndarray,
                    rec: dict[str, Any]) -> dict[str, Any]:
    """One reach of tune_obstacles: plan with the scene, execute in the sim with it; ``rec`` plus
    reached, collided (None: no plan, nothing executed), contacts, distance_m (m) and plan_ms."""
    p = backend.plan(handle, conf, target, q0, scene=scene)
    if "error" in p:
        return dict(rec, reached=False, collided=None, contacts=None, distance_m=None, plan_ms=None, error=p["error"])
    ex = backend.execute(p["commands"], p["commands"][0, :5], scene)
    c = int(ex.get("contacts", 0))
    return dict(rec, reached=bool(p["reached"]), collided=c > 0, contacts=c,
                distance_m=float(metrics.end_effector_distance(target, ex["final_hand"])),
                plan_ms=float(p["timing_ms"]["total"]))


def run(cfg: config.Config, home: Path, out: Path, quick: bool, keep_plan: bool = False,
        obstacles: bool = False, arm: bool = False, seeds: Sequence[int] | None = None) -> dict[str, Any]:
    """tune() in this process (LocalBackend); writes out/tune.json and returns its record.
    keep_plan: no plan grid (the configured settings), the corrections chosen on them.
    obstacles: tune_obstacles() instead (the obstacle experiment's plan.hand_clearance; with
    ``arm`` planner-arm's, on a model learned with ae.vision = arm; ``seeds``: pooled over the models
    of these babbling seeds)."""
    from reach.services.evaluator.backends import LocalBackend
    say = lambda m: print("tune:", m, flush=True)  # noqa: E731
    if obstacles:
        # quick: enough validation goals that every scene has a few straddling pairs
        sizes = dict(train=400, validation=200, reaches=4) if quick else dict(train=2400, validation=1200, reaches=60)
        rec = tune_obstacles(LocalBackend(cfg, home), cfg, progress=say, method="planner-arm" if arm else "planner",
                             seeds=seeds, **sizes)
    else:
        sizes = dict(train=400, validation=16) if quick else dict(train=2400, validation=cfg.eval.validation_goals)
        grid = {k: (getattr(cfg.plan, k),) for k in tuning.PLAN_GRID} if keep_plan else None
        rec = tune(LocalBackend(cfg, home), cfg, grid=grid, progress=say, **sizes)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tune.json").write_text(json.dumps(rec, indent=1))
    return rec


def summary(rec: dict[str, Any], cfg: config.Config, out: Path) -> str:
    """The choice in three lines: what was chosen, how to apply it, where the record is."""
    if "clearance" in rec:  # tune_obstacles' record
        c = rec["clearance"]
        shares = ", ".join(f"{t['clearance']:g} m {t['success']:.1%}" for t in c["trials"])
        head = (f"{rec['setup'].get('method', 'planner')}: chosen on {rec['setup']['validation_goals']} validation goals (seed {cfg.babble.validation_seed}), "
                f"{rec['setup']['reaches_per_scene']} reaches per scene at most: plan.hand_clearance={c['choice']} m "
                f"(success {shares}; configured {c['configured']})")
        if "ladder" in rec:
            lad = rec["ladder"]
            head += (f"; the clearance ladder {' -> '.join(f'{x:g}' for x in lad['choice'])} m: success "
                     f"{lad['score']:.1%}")
        if "error_ladder" in rec:
            e = rec["error_ladder"]
            t = next(t for t in e["trials"] if t["error_ladder"] == e["choice"])
            head += (f"; the error ladder {e['choice']} (x the body error): success {t['success']:.1%}, "
                     f"{t['collided'] or 0:.1%} of the executed collided")
    else:
        head = (f"chosen on {rec['setup']['validation_goals']} validation goals (seed {cfg.babble.validation_seed}): "
                f"{rec['plan']['choice']} (median {rec['plan']['score']:.3f} cm; configured {rec['plan']['configured']}); "
                f"LWLR k={rec['lwlr']['k']}, bandwidth={rec['lwlr']['bandwidth']} m; corrections "
                f"{rec['correct']['choice']} (mean {rec['correct']['score']:.4f} cm; "
                f"configured {rec['correct']['configured']})")
    return "\n".join([head, "apply with: reach " + " ".join(f"--set {s}" for s in rec["set"]) + " experiment ...",
                      f"record: {out / 'tune.json'}"])


def main(argv: list[str] | None = None) -> int:
    from reach.services.common.cli_args import add_config_args, load_config
    from reach.services.common.supervise import home_dir
    p = argparse.ArgumentParser(prog="reach tune", description=__doc__.split("\n\n")[0])
    add_config_args(p)
    p.add_argument("--quick", action="store_true",
                   help="small sizes (400 training trajectories, 16 goals; --obstacles: 200 goals, 4 reaches per scene)")
    p.add_argument("--out", default=f"runs/tune-{time.strftime('%Y%m%d-%H%M%S')}")
    p.add_argument("--keep-plan", dest="keep_plan", action="store_true",
                   help="no plan grid: choose the corrections on the configured plan settings")
    p.add_argument("--obstacles", action="store_true",
                   help="choose the obstacle experiment's clearance, clearance ladder and error ladder instead (E8's scenes)")
    p.add_argument("--arm", action="store_true",
                   help="with --obstacles: planner-arm's clearance (a model learned with ae.vision = arm)")
    args = p.parse_args(argv)
    cfg = load_config(args)
    rec = run(cfg, home_dir(cfg), Path(args.out), args.quick, args.keep_plan, args.obstacles, args.arm)
    print(summary(rec, cfg, Path(args.out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
