"""The learned planners against the classical pipeline on the same start/goal pairs, in one run:
free space and E8's five scenes (issues 13 and 14: "side by side with RRTConnect").

    .venv/bin/python benchmarks/bench_obstacles.py --home HOME [--pairs 50] [--set test] [--label L]

HOME is a REACH_HOME where E8 ran (`REACH_HOME=HOME reach experiment E8 --local`): its training
set and its two models, found by their settings (planner: the paper's layout; planner-arm:
ae.vision = arm, run with obstacle_scenes.ARM_SETTINGS). Pairs: E8's (obstacles.reach_pairs) on
the on-arc goal set of ``--set`` (test: babble.test_seed 3001, what E8 reports; validation:
1001), the first ``--pairs`` per scene; free space takes the box scene's pairs without the box.
Per pair, in turns: each learned planner's whole plan (ReachPlanner.plan with E8's settings:
the clearance ladder's retries included) and the pipeline's stages (IK, RRTConnect solve,
shortcutting, ruckig time law; rrtconnect.plan_rrtconnect, E8's seed per pair). A scene's first
plan builds its masks; that time is reported apart ("masks", the first plan's time) and the
pair is planned again for the medians. Prints and writes to docs/benchmarks.md (section
obstacles, obstacles_LABEL with --label) the medians and the ratios rrtconnect solve / planner and
pipeline / planner.
Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=50, help="pairs per scene (the first N of E8's)")
    ap.add_argument("--set", choices=("test", "validation"), default="test")
    ap.add_argument("--label", default="", help="section suffix (keeps an earlier run's section)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.evaluator import obstacles
    from reach.shared import config
    from reach.shared.baselines.rrtconnect import plan_rrtconnect
    from reach.shared.body.collision import CollisionChecker
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import goals
    from reach.shared.planning.reach_planner import ReachPlanner

    cfg, exp, seed, goals_set, q_starts = e8_goals(a.home, a.set)
    planners: dict[str, tuple[ReachPlanner, config.PlanConf]] = {}
    for method in obstacles.PLANNERS:
        mcfg, rp = e8_planner(a.home, cfg, exp, method)
        planners[method] = (rp, mcfg.plan)
        print(f"{method}: model {rp.model.version}")
    rows, specs = [], obstacle_scenes.by_name()
    for si, name in enumerate(["free"] + [s.name for s in obstacle_scenes.SCENES]):
        scene, pairs = e8_scene_pairs(cfg, exp, specs["box" if name == "free" else name], goals_set, q_starts, a.pairs)
        if name == "free":
            scene = None
        checker = CollisionChecker(cfg.robot, scene)
        t = {m: [] for m in planners}
        first = {m: None for m in planners}
        rrt = {k: [] for k in ("ik", "solve", "simplify", "time_law", "total")}
        for pair, k in enumerate(pairs):
            target, q0 = goals_set.goal[k], q_starts[goals_set.start_id[k]]
            for m, (rp, conf) in planners.items():
                for rep in range(2 if first[m] is None else 1):
                    t0 = time.perf_counter()
                    try:
                        rp.plan(conf, target=target, start_joints=q0, scene=scene)
                    except (ReachError, goals.Unreachable):
                        pass  # refused (every goal neuron inhibited): its time still counts
                    ms = 1e3 * (time.perf_counter() - t0)
                    if first[m] is None:
                        first[m] = ms
                    else:
                        t[m].append(ms)
            cp = plan_rrtconnect(cfg, q0, target, scene, seed=si * obstacles.SEED_STRIDE + pair, checker=checker)
            for key in rrt:
                rrt[key].append(cp.timing_ms[key])
        med = {m: float(np.median(v)) for m, v in t.items()}
        r = {key: float(np.median(v)) for key, v in rrt.items()}
        rows.append([name, len(pairs)] + [f"{med[m]:.2f}" for m in planners] + [f"{first[m]:.0f}" for m in planners]
                    + [f"{r['ik']:.2f}", f"{r['solve']:.2f}", f"{r['simplify']:.2f}", f"{r['time_law']:.2f}",
                       f"{r['total']:.2f}"]
                    + [f"{r['solve'] / med[m]:.2f} / {r['total'] / med[m]:.2f}" for m in planners])
        print(rows[-1], flush=True)
    header = (["scene", "pairs"] + [f"{m} ms" for m in planners] + [f"{m} first plan (masks) ms" for m in planners]
              + ["IK ms", "solve ms", "shortcut ms", "time law ms", "pipeline ms"]
              + [f"solve / {m}, pipeline / {m}" for m in planners])
    body = table(header, rows)
    print("\n" + body)
    write_section("obstacles" + (f"_{a.label}" if a.label else ""), body, dict(
        title="obstacles (issues 13, 14: the learned planners and IK + RRTConnect on the same pairs)" +
              (f", {a.label}" if a.label else ""),
        note=(f"ms, wall-clock medians over E8's first {a.pairs} pairs per scene of the {a.set} goals (seed {seed}); "
              "free = the box scene's pairs without obstacles. planner / planner-arm: ReachPlanner.plan with E8's "
              "settings (clearance ladder retries included), the scene's first plan apart (it builds the masks); "
              "pipeline = IK + RRTConnect solve + shortcutting + ruckig time law (shared/baselines/rrtconnect.py). "
              "Last columns: the pipeline's solve and its total over each planner's median (> 1: the planner is faster).")))


def e8_goals(home: Path, which: str):
    """(config, E8's experiment, the seed, its on-arc goal set in ``home``, E8's start poses) for
    ``which`` goals: "test" (babble.test_seed, what E8 reports) or "validation" (babble.validation_seed)."""
    from reach.services.common.store import DatasetStore
    from reach.services.evaluator.experiments import experiments
    from reach.shared import config
    from reach.shared.babbling import babble
    cfg = config.load(None)
    exp = experiments()["E8"]
    seed = cfg.babble.test_seed if which == "test" else cfg.babble.validation_seed
    return cfg, exp, seed, DatasetStore(home, f"test-s8-n{exp.test}-seed{seed}").load(), babble.start_poses(cfg, exp.starts)


def e8_planner(home: Path, cfg, exp, method: str, sets: list[str] | tuple = ()):
    """E8's learned planner ``method`` ("planner" or "planner-arm") in ``home``: (the config with
    its settings and ``sets`` after them, the ReachPlanner of the model learned with them)."""
    from reach.services.common import store
    from reach.services.evaluator import obstacles
    from reach.shared import config
    from reach.shared.planning.reach_planner import ReachPlanner
    mcfg = config.override(cfg, obstacles.planner_settings(exp, method) + list(sets))
    return mcfg, ReachPlanner(store.load_model(home, _model_for(home, mcfg, store)), cfg.task.dt)


def e8_scene_pairs(cfg, exp, spec, goal_set, q_starts: np.ndarray, limit: int | None):
    """(the scene of ``spec``, E8's first ``limit`` pairs of ``goal_set`` that the scene stands in
    the way of, from starts clear of it: obstacles.reach_pairs)."""
    from reach.services.evaluator import obstacles
    from reach.shared.body.collision import CollisionChecker
    scene = spec.scene(cfg)
    return scene, obstacles.reach_pairs(cfg, spec, CollisionChecker(cfg.robot, scene), goal_set, q_starts,
                                        exp.starts, limit)


def reach_counts(rp, conf, sim, scene, pair_ids, goal_set, q_starts: np.ndarray) -> np.ndarray:
    """(5,) int: E8's reaches ``pair_ids`` of ``goal_set`` (targets, from q_starts[start_id]) planned
    by ReachPlanner ``rp`` with PlanConf ``conf`` around ``scene``, each executed in ``sim`` with the
    scene: pairs, planned (not refused), reached, collided, successes (E8's tune rule: reached, no
    contact, the hand within 2 cm of the target)."""
    from reach.shared.errors import ReachError
    from reach.shared.planning import goals
    n = np.zeros(5, int)
    for k in pair_ids:
        target, q0 = goal_set.goal[k], q_starts[goal_set.start_id[k]]
        n[0] += 1
        try:
            p = rp.plan(conf, target=target, start_joints=q0, scene=scene)
        except (ReachError, goals.Unreachable):
            continue
        n[1] += 1
        n[2] += bool(p.reached)
        ex = sim.execute_in(scene, p.commands, start=p.commands[0, :5])
        n[3] += ex.contacts > 0
        n[4] += bool(p.reached) and ex.contacts == 0 and np.linalg.norm(ex.final_hand - target) < 0.02
    return n


def counts_cell(c: np.ndarray) -> str:
    """collided / planned (%), reached, successes of reach_counts' c."""
    return f"{c[3]} / {c[1]} ({100 * c[3] / max(c[1], 1):.1f} %), reached {c[2]}, successes {c[4]} / {c[0]}"


def e8_validation_plans(home: Path, pairs: int, skip: int = 0, sets: list[str] | tuple = ()):
    """E8's learned planners on the validation goals, scene by scene: yields (cfg, method, the
    ReachPlanner, the scene's spec, the scene, [(target (3,), start joints (5,), ReachPlan)] of
    E8's pairs ``skip`` .. ``pairs`` - 1), each planned once with E8's settings (``sets`` after them);
    a refused plan (the target inside an obstacle, or unreachable for the model) is left out."""
    from reach.services.evaluator import obstacles
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import goals
    cfg, exp, _, val, q_starts = e8_goals(home, "validation")
    for method in obstacles.PLANNERS:
        mcfg, rp = e8_planner(home, cfg, exp, method, sets)
        for spec in obstacle_scenes.SCENES:
            scene, idx = e8_scene_pairs(cfg, exp, spec, val, q_starts, pairs)
            idx = idx[skip:]
            plans = []
            for k in idx:
                target, q0 = val.goal[k], q_starts[val.start_id[k]]
                try:
                    plans.append((target, q0, rp.plan(mcfg.plan, target=target, start_joints=q0, scene=scene)))
                except (ReachError, goals.Unreachable):
                    continue
            yield cfg, method, rp, spec, scene, plans


def _model_for(home: Path, mcfg, store) -> str:
    """The newest model of ``home`` learned with mcfg's learning sections (ae, map, bundle)."""
    from reach.shared import config
    want = {s: config.to_dict(mcfg)[s] for s in ("ae", "map", "bundle")}
    for d in sorted((home / "models").glob("m-*"), reverse=True):
        # defaults filled in: a model learned before a setting existed was learned with its default
        try:
            got = config.to_dict(config.from_dict(store.model_manifest(home, d.name)["config"]))
        except config.ConfigError:  # a setting this code no longer knows: not a model of these settings
            continue
        if all(got.get(s) == v for s, v in want.items()):
            return d.name
    raise SystemExit(f"{home}: no model learned with {want}; run `REACH_HOME={home} reach experiment E8 --local`")


if __name__ == "__main__":
    main()
