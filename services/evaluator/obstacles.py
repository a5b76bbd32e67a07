"""The obstacle experiment (E8): the learned planner around obstacles, side by side with the
classical pipeline a MoveIt user would run (shared/baselines/rrtconnect.py) and the
obstacle-blind oracle and replay, on the scenes of shared/evaluation/obstacle_scenes.py.

Per scene (a condition): the eight-start model of E6's configuration, and the on-arc test goals
from the babbled starts that the scene stands in the way of (start and goal on opposite sides of
it, goal outside every obstacle plus the margin, the arm clear of the scene at the start), the
first ``exp.reaches`` of them. Per reach, on the same start/goal pair:

  planner     default mode with the scene's obstacles as inhibited neurons, plan.hand_clearance from
              the experiment's fixed settings (plan ms: ReachPlan's total); the paper's layout: the
              map knows the hand only
  planner-arm the same planner on a model learned with ae.vision = arm from the same episodes: the
              map knows elbow and wrist too, and inhibits a neuron whose predicted arm (shoulder -
              elbow - wrist - hand) meets an obstacle (obstacle_scenes.ARM_SETTINGS)
  rrtconnect  IK + RRTConnect + shortcutting + time law (plan ms: the pipeline's total)
  oracle      the test set's own trajectory (IK + minimum jerk), obstacle-blind
  replay      the replay baseline, obstacle-blind
  nn, lwlr    the learned inverse models (shared/evaluation/inverse_models.py; LWLR's k and
              bandwidth chosen on the validation goals as in the other experiments), a
              minimum-jerk move, obstacle-blind

Every method's commands are executed in a sim with the scene; the record adds the contact
report (shared/evaluation/obstacle_table.py). The report's tables: per scene x method collided
%, reached %, medians of end distance, joint path length, physical jerk and plan time; per scene
the plan-time ratio rrtconnect / planner and the issue's planner goals on the pairs rrtconnect
solved without contact.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from reach.shared import config
from reach.shared.babbling import babble, task
from reach.shared.baselines.rrtconnect import plan_rrtconnect
from reach.shared.body import features, kinematics
from reach.shared.body.collision import CollisionChecker
from reach.shared.config import Config
from reach.shared.evaluation import inverse_models, obstacle_scenes, obstacle_table, replay, scoring, test_sets
from reach.shared.learning.dataset import Dataset

METHODS = ("planner", "planner-arm", "rrtconnect", "oracle", "replay", "nn", "lwlr")
PLANNERS = ("planner", "planner-arm")  # the learned planners: one model each
SEED_STRIDE = 100_000  # rrtconnect's seed: scene index x this + pair


def _failed(method: str, exp: str, cond: str, k: int, target: np.ndarray, message: str, pair: int,
            plan_ms: float | None) -> dict:
    r = scoring.failed(method, exp, cond, k, target, message)
    r.update(contacts=None, collided=None, contact_links=[], max_penetration_m=None, path_length_q=None,
             plan_ms=plan_ms, pair=pair)
    return r


def reach_pairs(cfg: Config, spec: obstacle_scenes.SceneSpec, checker: CollisionChecker, test: Dataset,
                q_starts: np.ndarray, n_starts: int, limit: int | None) -> list[int]:
    """The test episodes the scene stands in the way of, from starts clear of it (first ``limit``)."""
    ok = obstacle_scenes.usable_starts(checker.is_valid, q_starts)
    idx = obstacle_scenes.straddling(cfg, spec, task.start_degs(cfg, n_starts), test.start_id, test.goal,
                                     checker.scene)
    idx = [int(k) for k in idx if ok[test.start_id[k]]]
    return idx if limit is None else idx[:limit]


def planner_settings(exp: Any, method: str) -> list[str]:
    """The settings a learned planner of E8 runs with: the experiment's fixed ones, and for
    planner-arm obstacle_scenes.ARM_SETTINGS after them."""
    return list(exp.fixed) + (list(obstacle_scenes.ARM_SETTINGS) if method == "planner-arm" else [])


def run_scene(backend, cfg: Config, exp: Any, si: int, spec: obstacle_scenes.SceneSpec, handles: dict[str, Any],
              test: Dataset, q_starts: np.ndarray, train: Dataset, emit: Callable | None = None,
              lwlr: dict | None = None) -> list[dict]:
    """Every method on every reach of one scene; returns the records. handles: learned planner
    method -> the backend's model handle; lwlr: LWLR's k and bandwidth (None: the configured ones)."""
    lwlr = lwlr or dict(k=cfg.eval.lwlr_k, bandwidth=cfg.eval.lwlr_bandwidth)
    scene = spec.scene(cfg)
    checker = CollisionChecker(cfg.robot, scene)
    lo, hi = backend.model_norm(handles["planner"])  # the joints' ranges: the same data, the same in both
    dt, name = cfg.task.dt, spec.name
    # plan.hand_clearance among each planner's settings
    plan_confs = {m: config.override(cfg, planner_settings(exp, m)).plan for m in handles}
    rows: list[dict] = []
    babbled = inverse_models.babbled_samples(train)
    for pair, k in enumerate(reach_pairs(cfg, spec, checker, test, q_starts, exp.starts, exp.reaches)):
        target, q0 = test.goal[k], q_starts[test.start_id[k]]
        start_hand = kinematics.fk_hand(q0)
        new: list[dict] = []

        def scored(method, ex, path_q, cmd, plan_ms, **kw) -> dict:
            r = scoring.score(method, exp.name, name, k, target, q0, ex, path_q, cmd, lo, hi, dt, start_hand, **kw)
            r.update(obstacle_table.contact_fields(ex, cmd, plan_ms, pair), _executed=ex["hand"])
            return r

        for method, handle in handles.items():
            p = backend.plan(handle, plan_confs[method], target, q0, scene=scene)
            if "error" in p:
                new.append(_failed(method, exp.name, name, k, target, p["message"], pair, None))
                continue
            ex = backend.execute(p["commands"], p["commands"][0, :5], scene)
            new.append(scored(method, ex, p["path_q"], p["commands"], p["timing_ms"]["total"], steps=p["steps"],
                              path_latent=p["path_latent"], reached=bool(p["reached"])))
            new[-1]["_planned"] = p["predicted_hand"]
        cp = plan_rrtconnect(cfg, q0, target, scene, seed=si * SEED_STRIDE + pair, checker=checker)
        if not cp.ok:
            new.append(_failed("rrtconnect", exp.name, name, k, target, cp.reason, pair, cp.timing_ms["total"]))
        else:
            ex = backend.execute(cp.commands, q0, scene)
            new.append(scored("rrtconnect", ex, cp.commands[:, :5], cp.commands, cp.timing_ms["total"], reached=True))
        ocmd = test.episode(k)[:, features.MOTOR]
        new.append(scored("oracle", backend.execute(ocmd, q0, scene), ocmd[:, :5], ocmd, None))
        j = replay.choice(train, q_starts, q0, target)
        rcmd = replay.commands(train, j, q0, dt, cfg.task.min_duration_s)
        new.append(scored("replay", backend.execute(rcmd, q0, scene), rcmd[:, :5], rcmd, None))
        # the learned inverse models a researcher would pick first: obstacle-blind, like the oracle
        for method, q_goal in inverse_models.joint_goals(babbled, target, lwlr["k"], lwlr["bandwidth"]):
            icmd = inverse_models.commands(q0, q_goal, cfg)
            new.append(scored(method, backend.execute(icmd, q0, scene), icmd[:, :5], icmd, None))
        for r in new:
            arrays = {key: r.pop(key) for key in [x for x in r if x.startswith("_")]}
            if emit:
                emit(r, arrays)
        rows += new
    return rows


def run_obstacles(backend, cfg: Config, exp: Any, progress: Callable[[str, int, int], None] | None = None,
                  emit: Callable | None = None) -> tuple[list[dict], dict]:
    """Every scene of ``exp`` (exp.conditions: scene names); returns (rows, extra) where extra
    holds the report's tables (``_tables``)."""
    tr_name, train = backend.dataset("train", exp.train, exp.starts, cfg.babble.seed)
    _, test = backend.dataset(test_sets.ON_ARC.kind, exp.test, exp.starts, cfg.babble.test_seed)
    _, validation = backend.dataset(test_sets.ON_ARC.kind, min(cfg.eval.validation_goals, exp.test), exp.starts,
                                    cfg.babble.validation_seed)
    q_starts = babble.start_poses(cfg, exp.starts)
    handles = {m: backend.learn(config.override(cfg, planner_settings(exp, m)), tr_name) for m in PLANNERS}
    specs = obstacle_scenes.by_name()
    lwlr = None
    if cfg.eval.lwlr_choose:  # on the validation goals, as the other experiments choose it
        lwlr = inverse_models.choose_lwlr(inverse_models.babbled_samples(train), validation.goal)
    rows: list[dict] = []
    for si, name in enumerate(exp.conditions):
        if progress:
            progress(f"{exp.name} {name}", si, len(exp.conditions))
        rows += run_scene(backend, cfg, exp, si, specs[name], handles, test, q_starts, train, emit, lwlr)
    if progress:
        progress(exp.name, len(exp.conditions), len(exp.conditions))
    scenes = list(exp.conditions)
    G = obstacle_table.GOALS
    tables = [dict(caption="Obstacles: per scene and method (collided: executions with an arm-obstacle contact; "
                           "reached: the plan says so, rrtconnect: found a path; oracle, replay, nn and lwlr are obstacle-blind)",
                   columns=obstacle_table.COLUMNS, rows=obstacle_table.table(rows, scenes, METHODS)),
              dict(caption="Obstacles: planning time and the planner's goals on the pairs rrtconnect solved without "
                           f"contact (goals: collided <= {G['collided']:g} %, reached >= {G['reached']:g} %, median end "
                           f"distance <= {G['end_cm']:g} cm; time ratio >= {G['time_ratio']:g})",
                   columns=obstacle_table.RATIO_COLUMNS, rows=obstacle_table.ratio_table(rows, scenes, PLANNERS)),
              dict(caption="Obstacles: which arm bodies touched, per scene and method",
                   columns=obstacle_table.LINKS_COLUMNS, rows=obstacle_table.links_table(rows, scenes, METHODS)),
              dict(caption="Obstacles: the learned planners' settings, applied in this order, a later one replacing an "
                           "earlier (each on its own model, learned from the same episodes; plan.clearance_ladder "
                           "tried largest first, plan.hand_clearance last)",
                   columns=["method", "settings"],
                   rows=[[m, ", ".join(planner_settings(exp, m))] for m in PLANNERS]),
              dict(caption="Obstacles: the scenes (shared/evaluation/obstacle_scenes.py)",
                   columns=["scene", "arc deg", "what", "margin (m)"],
                   rows=[[s, specs[s].arc_deg, specs[s].what, specs[s].margin] for s in scenes])]
    return rows, {"_tables": tables}


def readme_table(report: dict) -> str:
    """The README's E8 table from a report.json (its dict): per scene the collided % of every
    method, the reached % and median end distance of the planners and rrtconnect, and the median
    plan times with the ratio rrtconnect / planner; the README holds this text exactly
    (tests/unit/test_obstacle_experiment.py)."""
    from reach.services.evaluator.markdown import fmt
    main, ratio = report["experiments"]["E8"]["tables"][:2]
    cols, rcols = main["columns"], ratio["columns"]
    cell = {(r[0], r[1]): r for r in main["rows"]}
    scenes = list(dict.fromkeys(r[0] for r in main["rows"]))
    methods = [m for m in METHODS if any((s, m) in cell for s in scenes)]
    planners = [m for m in ("planner", "planner-arm", "rrtconnect") if m in methods]

    def get(s: str, m: str, col: str) -> str:
        r = cell.get((s, m))
        v = None if r is None else r[cols.index(col)]
        return "–" if v is None or v == "–" else fmt(v)

    rat = {(r[0], r[1]): r[rcols.index("plan time rrtconnect / planner (median)")] for r in ratio["rows"]}
    head = ("| scene | collided %: " + " / ".join(methods) + " | reached %: " + " / ".join(planners)
            + " | end dist median (cm): " + " / ".join(planners) + " | plan median (ms): " + " / ".join(planners)
            + " | rrtconnect / planner time: " + " / ".join(p for p in planners if p != "rrtconnect") + " |")
    lines = [head, "|---|---|---|---|---|---|"]
    for s in scenes:
        lines.append(f"| {s} | " + " / ".join(get(s, m, "collided %") for m in methods)
                     + " | " + " / ".join(get(s, m, "reached %") for m in planners)
                     + " | " + " / ".join(get(s, m, "end dist median (cm)") for m in planners)
                     + " | " + " / ".join(get(s, m, "plan median (ms)") for m in planners)
                     + " | " + " / ".join(fmt(rat[(s, p)]) if isinstance(rat.get((s, p)), (int, float)) else "–"
                                          for p in planners if p != "rrtconnect") + " |")
    return "\n".join(lines)
