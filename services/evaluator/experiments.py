"""The paper's experiments (section VI) and E6, run through a backend (services/evaluator/
backends.py): in this process (fast) or through the real services over Zenoh. Both backends call
the same functional core with the same seeds, so they give the same numbers
(tests/service/test_evaluator.py).

Per test goal and condition, every method on the same goals (shared/evaluation/scoring.py):
the default planner, the faithful Alg. 2 (one goal neuron) and its graded-goal-group variant, the
oracle (the test set's own IK + minimum-jerk trajectory) and the replay baseline (shared/evaluation/replay.py). Distances come from executing
every method's commands in the sim; norm jerk is computed on what the arm executed, the commanded
joint positions every task.dt, for every method alike, normalised with the model's min-max of the
commanded joint positions, unit step (shared/evaluation/metrics.py); the learned planners also get
the paper's per-neuron norm jerk of their planned joint path (path_jerk: one point per fired
neuron, default mode after its smoothing); physical jerk (rad/s^3) on the executed commands. The
test sets are in shared/evaluation/test_sets.py. Two learned baselines fitted on the same
babbled samples the model learned from, no oracle (shared/evaluation/inverse_models.py): the NN
and the LWLR inverse model, each a minimum-jerk move from the test start executed in the sim.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from reach.shared.babbling import babble
from reach.shared import config
from reach.shared.body import features
from reach.shared.planning import goals
from reach.shared.evaluation import inverse_models, obstacle_scenes, replay, scoring, test_sets
from reach.shared.evaluation.scoring import METHODS  # noqa: F401 - kept under its old name here
from reach.shared.config import Config
from reach.shared.errors import ReachError
from reach.shared.learning.dataset import Dataset
from reach.shared.baselines.rrtconnect import plan_rrtconnect
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import Scene

log = logging.getLogger("reach.evaluator")

# (plan.mode, method) of the learned planners the evaluator runs on every test goal
PLANNER_METHODS = (("default", "planner"), ("faithful", "faithful"), ("faithful-group", "faithful-group"),
                   ("weighted", "weighted"))
RRT_SEED = 7_000_000  # rrtconnect's seed on test goal k: this + k (E8's seeds are scene x 100,000 + pair)


@dataclass
class Experiment:
    name: str
    title: str
    starts: int
    variable: str  # config key that varies (or "train_size", "test_set")
    conditions: list[Any]
    fixed: list[str]  # config overrides for every condition
    trend: str  # the paper's reported trend, in words
    expect: dict[str, Any] = field(default_factory=dict)
    train: int = 700
    test: int = 300
    reaches: int | None = None  # per condition, at most (the obstacle experiment); None: every test goal
    in_all: bool = True  # run by ``all`` (the paper's protocol and E6); else by its name only
    test_set: str = "on-arc"  # the test set (shared/evaluation/test_sets.py) when the variable is not test_set

    def label(self, c: Any) -> str:
        short = {"ae.latent_dim": "|A'|", "bundle.phi": "phi", "map.resolution_factor": "res",
                 "bundle.variant": "", "train_size": "train", "test_set": "", "scene": "",
                 "bundle.eta_D": "eta_D"}.get(self.variable, self.variable)
        if self.variable == "episodes_since_growth":  # E10: "before growth", then "N episodes"
            return c if isinstance(c, str) else f"{int(c)} episodes"
        if self.variable == "map.resolution_factor":
            return "medRes" if float(c) == 1 else f"{int(c)}x medRes"
        return f"{short}={c}" if short else str(c)


def experiments(quick: bool = False) -> dict[str, Experiment]:
    """E1..E6 (and E5b, eta_D; E8, obstacles; E9, starts off the babbled ones; E10, growth) with the paper's sizes (700/300 one start, 2400/1200 eight starts), or quick sizes."""
    one = dict(train=150, test=30) if quick else dict(train=700, test=300)
    eight = dict(train=400, test=40) if quick else dict(train=2400, test=1200)
    return {
        "E1": Experiment("E1", "Varying |A'| (Fig. 7)", 1, "ae.latent_dim", [3, 4, 5], ["bundle.phi=1"],
                         "jerk and end-effector error decrease as |A'| grows from 3 to 5",
                         {"distance": "decreasing", "jerk": "decreasing"}, **one),
        "E2": Experiment("E2", "Varying the training size (Table I, Fig. 8)", 1, "train_size",
                         [30, 60, 90, 120, 150] if quick else [100, 200, 300, 500, 700],
                         ["ae.latent_dim=5", "bundle.phi=1"],
                         "autoencoder accuracy and end-effector error improve with more babbling, little change after 300",
                         {"distance": "decreasing"}, **one),
        "E3a": Experiment("E3a", "Varying bundle width phi, one start (Fig. 9)", 1, "bundle.phi", [1, 3, 6, 10],
                          ["ae.latent_dim=5"], "wider bundles: slightly lower error, slightly higher jerk",
                          {"distance": "decreasing", "jerk": "increasing"}, **one),
        "E3b": Experiment("E3b", "Varying bundle width phi, eight starts (Fig. 10)", 8, "bundle.phi", [1, 3, 6],
                          ["ae.latent_dim=6"], "wider bundles: lower error, higher median jerk",
                          {"distance": "decreasing", "jerk": "increasing"}, **eight),
        "E4": Experiment("E4", "Varying the map resolution (Fig. 11)", 8, "map.resolution_factor", [1.0, 2.0, 3.0],
                         ["ae.latent_dim=6", "bundle.phi=3"], "coarser maps: jerkier, same end-effector error",
                         {"distance": "flat", "jerk": "increasing"}, **eight),
        "E5": Experiment("E5", "Varying bundle formation (Fig. 12)", 8, "bundle.variant", ["lnr", "fix", "par"],
                         ["ae.latent_dim=6", "bundle.phi=3"],
                         "same error; fix jerkiest, par jerkier than lnr (mean jerk 0.015 lnr, 0.02 par)",
                         {"distance": "flat", "jerk": {"order": ["lnr", "par", "fix"]}}, **eight),
        "E5b": Experiment("E5b", "Varying the Hebbian rate eta_D of eq. 1 (beyond the paper's figures)", 8,
                          "bundle.eta_D", [1.0, 0.1, 0.01], ["ae.latent_dim=6", "bundle.phi=3"],
                          "the paper says only that eta_D is small; we use 1, which sets how large the summed weights "
                          "F at hubs become (the reason given for replacing eq. 3 in the default mode)", {}, **eight),
        "E6": Experiment("E6", "Generalization: held-out starts, off-arc goals (beyond the paper)", 8, "test_set",
                         ["on-arc", "held-out starts", "off-arc goals"], ["ae.latent_dim=6", "bundle.phi=3"],
                         "not in the paper: replay is near perfect on the paper's protocol; bundles should compose "
                         "segments where replay cannot", {}, **eight),
        "E9": Experiment("E9", "Starts anywhere: held-out, jittered and pushed starts (beyond the paper)", 8,
                         "test_set", ["held-out starts", "jittered starts", "pushed starts"],
                         ["ae.latent_dim=6", "bundle.phi=3"],
                         "not in the paper (issue 11): from starts no babbled trajectory began at, the planner "
                         "enters the map by a direct move to the nearest reachable neuron (plan.entry)", {}, in_all=False, **eight),
        # learning curves (issue 11): how much babbling is enough, on three test sets; "E7" runs all three
        **{f"E7{x}": Experiment(f"E7{x}", f"Learning curve, {ts} (beyond the paper)", 8, "train_size",
                                [50, 100, 200] if quick else [100, 200, 400, 800, 1600, 2400],
                                ["ae.latent_dim=6", "bundle.phi=3"],
                                "the paper's open question: how much babbling is enough (the babbling strategy is "
                                "babble.strategy)", {}, in_all=False, test_set=ts,
                                **(dict(train=200, test=40) if quick else dict(train=2400, test=300)))
           for x, ts in (("a", "on-arc"), ("b", "held-out starts"), ("c", "off-arc goals"))},
        # growth (issue 11 item 5, services/evaluator/growth.py): checkpoints in episodes since the forearm grew
        "E10": Experiment("E10", "Growth: the forearm 10 % longer after learning, online bundle learning with and "
                          "without eq. 1's decay (beyond the paper)", 8, "episodes_since_growth",
                          ["before growth", *([0, 20, 40] if quick else [0, 50, 100, 200, 400, 800, 1600, 2400])],
                          ["ae.latent_dim=6", "bundle.phi=3"],
                          "the paper: eq. 1's slow decay tau_D is there \"to allow these connections to adapt to "
                          "changes in body dynamics (e.g., due to growth)\"", {}, in_all=False,
                          **(dict(train=200, test=20) if quick else dict(train=2400, test=300))),
        # the obstacle experiment (services/evaluator/obstacles.py): one condition per scene
        "E8": Experiment("E8", "Obstacles: inhibited neurons against IK + RRTConnect (beyond the paper)", 8, "scene",
                         [s.name for s in obstacle_scenes.SCENES],
                         ["ae.latent_dim=6", "bundle.phi=3", obstacle_scenes.AE_SETTING, *obstacle_scenes.HAND_SETTINGS],
                         "not in the paper (its closing section): the planner avoids the obstacles the map sees "
                         "at a fraction of the classical pipeline's planning time", {},
                         reaches=4 if quick else 200, in_all=False, **(dict(train=400, test=60) if quick else
                                                         dict(train=2400, test=1200))),
    }


# --- the runner -------------------------------------------------------------------------------

def run_condition(backend, cfg: Config, exp: Experiment, cond: Any, test: Dataset, q_test: np.ndarray,
                  train: Dataset, q_train_starts: np.ndarray, dataset: str,
                  emit: Callable[[dict], None] | None = None, handle: Any = None,
                  validation: Dataset | None = None) -> tuple[list[dict], dict]:
    """Every method on every test goal of one condition; returns (rows, model metrics and the
    parameters chosen on the validation goals). q_test: (E, 5) rad, each test episode's start. validation: the goals of babble.validation_seed
    that LWLR's k and bandwidth are chosen on (cfg.eval.lwlr_choose; None: the configured ones)."""
    from reach.shared.body import kinematics
    label = exp.label(cond)
    if handle is None:
        ccfg = config.override(cfg, exp.fixed + ([f"{exp.variable}={cond}"] if "." in exp.variable else []))
        handle = backend.learn(ccfg, dataset)
    lo, hi = backend.model_norm(handle)
    dt = cfg.task.dt
    babbled = inverse_models.babbled_samples(train)
    corr = backend.corrector(handle, cfg)
    free = CollisionChecker(cfg.robot, Scene())  # rrtconnect's validity checks: no obstacle here
    lwlr = dict(k=cfg.eval.lwlr_k, bandwidth=cfg.eval.lwlr_bandwidth, chosen_on=None)
    if cfg.eval.lwlr_choose and validation is not None:
        lwlr = inverse_models.choose_lwlr(babbled, validation.goal)
        lwlr["chosen_on"] = f"{validation.n_episodes} validation goals, seed {cfg.babble.validation_seed}"
    rows = []
    for k in range(test.n_episodes):
        first = len(rows)
        target, q0 = test.goal[k], q_test[k]
        start_hand = kinematics.fk_hand(q0)
        for mode, method in PLANNER_METHODS:
            conf = dataclasses.replace(cfg.plan, mode=mode)
            p = backend.plan(handle, conf, target, q0)
            if "error" in p:
                rows.append(scoring.failed(method, exp.name, label, k, target, p["message"]))
                continue
            ex = backend.execute(p["commands"], p["commands"][0, :5])
            rows.append(scoring.score(method, exp.name, label, k, target, q0, ex, p["path_q"], p["commands"], lo, hi,
                                      dt, start_hand, p["steps"], p["path_latent"], bool(p["reached"]),
                                      p.get("reason")))
            rows[-1].update(_executed=ex["hand"], _planned=p["predicted_hand"], _q=ex.get("q"))
            if method == "planner":
                rows.append(_corrected(backend, corr, exp.name, label, k, target, q0, p, ex, lo, hi, dt, start_hand))
            if k == 0 and method == "planner" and emit is not None and hasattr(backend, "recorded_plan"):
                try:  # its map activity, for the recording (the numbers above come from the plan already made)
                    rows[-1]["_recorded"] = backend.recorded_plan(handle, conf, target, q0)
                except goals.Unreachable:
                    pass
        # oracle: the test set's own trajectory is the oracle plan, already executed in the sim
        ocmd = test.episode(k)[:, features.MOTOR]
        ex = dict(hand=test.episode_hand(k), final_hand=test.episode_hand(k)[-1])
        rows.append(scoring.score("oracle", exp.name, label, k, target, q0, ex, None, ocmd, lo, hi, dt,
                                  start_hand))
        rows[-1].update(_executed=ex["hand"])
        # replay: nearest babbled trajectory, from the test start
        j = replay.choice(train, q_train_starts, q0, target)
        rcmd = replay.commands(train, j, q0, dt, cfg.task.min_duration_s)
        ex = backend.execute(rcmd, q0)
        rows.append(scoring.score("replay", exp.name, label, k, target, q0, ex, None, rcmd, lo, hi, dt,
                                  start_hand))
        rows[-1].update(_executed=ex["hand"])
        # the classical pipeline a roboticist would run (IK + RRTConnect + shortcutting + time law,
        # shared/baselines/rrtconnect.py): the body's kinematic model, as the oracle, not babbling
        try:
            cp = plan_rrtconnect(cfg, q0, target, None, seed=RRT_SEED + k, checker=free)
        except ReachError as e:  # bad input, e.g. a start outside the joint limits (a failed plan is cp.ok False)
            log.warning("rrtconnect on %s %s test %d: %s: %s", exp.name, label, k, type(e).__name__, e)
            rows.append(scoring.failed("rrtconnect", exp.name, label, k, target, f"{type(e).__name__}: {e}"))
        else:
            if cp.ok:
                ex = backend.execute(cp.commands, q0)
                rows.append(scoring.score("rrtconnect", exp.name, label, k, target, q0, ex, cp.commands[:, :5],
                                          cp.commands, lo, hi, dt, start_hand))
                rows[-1].update(_executed=ex["hand"], plan_ms=cp.timing_ms["total"])
            else:
                rows.append(scoring.failed("rrtconnect", exp.name, label, k, target, cp.reason))
        # learned inverse models on the babbled samples: a joint goal, a minimum-jerk move from q0
        for method, q_goal in inverse_models.joint_goals(babbled, target, lwlr["k"], lwlr["bandwidth"]):
            icmd = inverse_models.commands(q0, q_goal, cfg)
            ex = backend.execute(icmd, q0)
            rows.append(scoring.score(method, exp.name, label, k, target, q0, ex, None, icmd, lo, hi, dt,
                                      start_hand))
            rows[-1].update(_executed=ex["hand"])
        for r in rows[first:]:
            arrays = {key: r.pop(key) for key in [x for x in r if x.startswith("_")]}
            if emit:
                emit(r, arrays)
    mm = dict(backend.model_metrics(handle))
    mm.update(lwlr_k=lwlr["k"], lwlr_bandwidth=lwlr["bandwidth"], lwlr_val_cm=(
        100 * lwlr["score_m"] if "score_m" in lwlr else None))
    return rows, mm


def _corrected(backend, corr, exp: str, label: str, k: int, target: np.ndarray, q0: np.ndarray, p: dict, ex: dict,
               lo: np.ndarray, hi: np.ndarray, dt: float, start_hand: np.ndarray) -> dict:
    """The planner's executed move followed by corrective submovements (shared/planning/
    corrections.py) on the hand the sim reports; each submovement one execute from where the arm
    rests. Scored on the whole: the commands of the move and of every submovement, in order."""
    cmds, hands, end = [p["commands"]], [ex["hand"]], [ex["final_hand"]]

    def execute(cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = backend.execute(cmd, cmd[0, :5])
        cmds.append(cmd)
        hands.append(e["hand"])
        end[0] = e["final_hand"]
        return e["final_q"], e["final_hand"]

    tr = corr.run(ex["final_q"], ex["final_hand"], target, execute)
    final = dict(hand=np.vstack(hands), final_hand=end[0])
    row = scoring.score("corrected", exp, label, k, target, q0, final, p["path_q"], np.vstack(cmds), lo, hi, dt,
                        start_hand, p["steps"], p["path_latent"], bool(p["reached"]), p.get("reason"))
    row.update(submovements=tr.n, corrections=tr.stopped)
    row.update(_executed=final["hand"])
    return row


# per condition: the model's metrics (Table I) and the parameters chosen on the validation goals
EXTRA_KEYS = ("test_rmse", "test_explained_variance", "n_neurons", "n_connected", "n_synapses", "seconds_total",
              "lwlr_k", "lwlr_bandwidth", "lwlr_val_cm")


def run_experiment(backend, cfg: Config, exp: Experiment, progress: Callable[[str, int, int], None] | None = None,
                   emit: Callable[[dict], None] | None = None) -> tuple[list[dict], dict]:
    """Every condition of ``exp``; returns (rows, extra: Table I and model figures per condition)."""
    if exp.variable == "scene":  # the obstacle experiment runs its own methods per scene
        from reach.services.evaluator.obstacles import run_obstacles
        return run_obstacles(backend, cfg, exp, progress, emit)
    if exp.variable == "episodes_since_growth":  # growth: its own arms, in process
        from reach.services.evaluator.growth import run_growth
        return run_growth(backend, cfg, exp, progress, emit)
    seed, tseed = cfg.babble.seed, cfg.babble.test_seed
    tr_name, train = backend.dataset("train", exp.train, exp.starts, seed)
    # the validation goals (on the arc, from the babbled starts): parameter choices only
    n_val = min(cfg.eval.validation_goals, exp.test)
    _, validation = backend.dataset("test", n_val, exp.starts, cfg.babble.validation_seed)
    q_train = babble.start_poses(cfg, exp.starts)
    tests: dict[str, tuple[Dataset, np.ndarray]] = {}
    sets = test_sets.for_variable(exp.variable, exp.conditions) if exp.variable == "test_set" else (
        test_sets.SETS[exp.test_set],)
    for ts in sets:
        _, t = backend.dataset(ts.kind, exp.test, exp.starts, tseed)
        tests[ts.label] = (t, test_sets.episode_starts(cfg, ts, exp.starts, t))
    rows, extra = [], {}
    total = len(exp.conditions)
    handle = None
    for i, cond in enumerate(exp.conditions):
        if progress:
            progress(f"{exp.name} {exp.label(cond)}", i, total)
        ds_name = tr_name
        train_c = train
        if exp.variable == "train_size":
            ds_name, train_c = backend.dataset("train", int(cond), exp.starts, seed)
        if exp.variable == "test_set":
            test, q_test = tests[cond]
            if handle is None:
                ccfg = config.override(cfg, exp.fixed)
                handle = backend.learn(ccfg, ds_name)
        else:
            test, q_test = tests[exp.test_set]
        r, mm = run_condition(backend, cfg, exp, cond, test, q_test, train_c, q_train, ds_name, emit, handle,
                              validation)
        rows += r
        extra[exp.label(cond)] = {k: mm.get(k) for k in EXTRA_KEYS}
    if progress:
        progress(exp.name, total, total)
    return rows, extra


def meta_for(exps: dict[str, Experiment], extras: dict[str, dict], run: dict) -> dict:
    """The report writer's meta: titles, conditions, the paper's trends, Table I."""
    out = {"run": run, "experiments": {}}
    for name, e in exps.items():
        m = dict(title=e.title, trend=e.trend, variable=e.variable, conditions=[e.label(c) for c in e.conditions],
                 expect=e.expect, notes=f"{e.starts} start(s), {e.train} training trajectories, {e.test} test goals; "
                                        f"fixed: {', '.join(e.fixed) or 'defaults'}")
        ex = extras.get(name, {})
        if "_tables" in ex:  # the experiment made its own tables (obstacles)
            m["tables"] = ex["_tables"]
        elif ex:
            m["tables"] = [dict(caption="Autoencoder and map per condition (Table I for E2; paper: 700 -> RMSE 0.049, "
                                        "variance 0.97); LWLR's k and bandwidth chosen on the validation goals "
                                        "(median forward-kinematics error there)",
                                columns=["condition", "test RMSE", "test explained variance", "neurons", "connected",
                                         "synapses", "learn s", "LWLR k", "LWLR bandwidth (m)",
                                         "LWLR validation (cm)"],
                                rows=[[c, *(_r(v.get(k)) for k in EXTRA_KEYS)] for c, v in ex.items()])]
        out["experiments"][name] = m
    return out


def _r(v: Any) -> Any:
    return round(v, 4) if isinstance(v, float) else v
