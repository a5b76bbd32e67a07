"""The growth experiment (E10, issue 11 item 5): learn on the Meka's arm, lengthen its forearm
by 10 % (robot.forearm_scale = 1.1), babble on in batches on the grown arm with online bundle
learning after each batch (the autoencoder and the neurons fixed, as the paper has them), and
measure the planner after each batch on fixed test goals on the grown arm.

The protocol (in process only: the models go from batch to batch in memory):

- learn E6's configuration (``exp.fixed``) on ``exp.train`` episodes of the training seed,
  eight starts, on the Meka's arm: one autoencoder and one map for every arm below;
- arms, each eq. 1 integrated over the same data with its own tau_D (shared/evaluation/growth.py,
  ``rebundled``): ``decay`` the configured bundle.tau_D (the paper's decay), ``no-decay``
  tau_D = inf, ``short-decay`` the shortest-recovering of SHORT_TAU on the validation goals;
- after growth the same babbling for every arm: training-seed episodes ``exp.train``,
  ``exp.train`` + 1, ... (the babbling simply goes on), planned by the oracle of the grown arm
  (its IK on the grown forearm, so the new reaches end on the arc as the robot now sees it),
  from the babbled start postures, executed in a sim of the grown arm; batches end at the
  checkpoints ``exp.conditions`` (episodes since growth; online_update after each batch);
- at every checkpoint (0: just grown, before any new babbling) the default planner (plan.*
  defaults) on ``exp.test`` test-seed goals on the arc from the babbled starts, executed in the
  grown sim; the reference ``before growth``: each arm's model on the Meka's arm, same goals;
- recovery (the rule, fixed before the run): the first checkpoint whose median distance is
  within TOLERANCE (10 %) of that arm's median before growth.

The validation goals (babble.validation_seed) choose the short tau_D and nothing else; the test
goals are only reported.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from reach.shared import config
from reach.shared.babbling import babble
from reach.shared.config import Config
from reach.shared.errors import BadRequest
from reach.shared.evaluation import growth
from reach.shared.learning.learn import online_update

SCALE = 1.1  # the grown forearm, x the Meka's
TOLERANCE = 0.10  # recovered: median within 10 % of the median before growth
# s: candidates for the short tau_D. A synapse unused for growth.PRUNE_TAU x tau_D leaves B: after
# about 1030, 3100, 10300 s of babbling (380, 1150, 3800 episodes of about 2.7 s)
SHORT_TAU = (10.0, 30.0, 100.0)
BEFORE = "before growth"
ARMS = ("decay", "no-decay", "short-decay")


def label(n: int) -> str:
    """A checkpoint's condition label."""
    return f"{int(n)} episodes"


def _batches(gcfg: Config, sim, seed: int, first_id: int, checkpoints: list[int], q_starts: np.ndarray) -> list:
    """The grown arm's babbling, one Dataset per batch (checkpoints[i - 1] .. checkpoints[i])."""
    return [growth.babble_batch(gcfg, sim, seed, list(range(first_id + a, first_id + b)), q_starts)
            for a, b in zip(checkpoints[:-1], checkpoints[1:])]


def _synapses(B, B_before) -> dict[str, int]:
    """Synapse counts of B against B before growth: total, kept from before, new, gone."""
    kept = int(B_before.multiply(B).nnz)
    return dict(synapses=int(B.nnz), kept=kept, new=int(B.nnz) - kept, gone=int(B_before.nnz) - kept)


def curve(planner_of: Callable, model, batches: list, acfg: Config, gcfg: Config, sim_g, goals: np.ndarray,
          q0: np.ndarray, checkpoints: list[int], exp: str, method: str,
          emit: Callable | None = None) -> tuple[list[dict], list[dict]]:
    """One arm after growth: the records at every checkpoint and the model's figures there.
    acfg: the arm's configuration (its tau_D), on the Meka's arm; gcfg: the grown arm's."""
    rows, stats, B_before = [], [], model.B
    for i, n in enumerate(checkpoints):
        if i > 0:
            model = online_update(model, batches[i - 1], acfg)
        r = growth.reaches(planner_of(model), gcfg, sim_g, goals, q0, exp, label(n), method)
        for x in r:
            if emit:
                emit(x, {})
        rows += r
        stats.append(dict(episodes=n, median_cm=growth.median_cm(r), clock_s=model.clock,
                          **_synapses(model.B, B_before)))
    return rows, stats


def choose_short_tau(planner_of, base, train, batches, ccfg, gcfg, sim_g, val, q_val, checkpoints,
                     exp: str) -> tuple[float, list[list[Any]]]:
    """The short tau_D: of SHORT_TAU, the one whose validation medians after growth (checkpoints
    > 0) have the smallest mean; returns it and the table of the choice."""
    table, best = [], (math.inf, SHORT_TAU[0])
    for tau in SHORT_TAU:
        acfg = growth.with_tau(ccfg, tau)
        model = growth.rebundled(base, train, acfg)
        _, st = curve(planner_of, model, batches, acfg, gcfg, sim_g, val, q_val, checkpoints, exp, "validation")
        after = [s["median_cm"] for s in st if s["episodes"] > 0]
        score = float(np.mean(after))
        table.append([tau, round(score, 4), *(round(s["median_cm"], 4) for s in st)])
        best = min(best, (score, tau))
    return best[1], table


def run_growth(backend, cfg: Config, exp: Any, progress: Callable[[str, int, int], None] | None = None,
               emit: Callable | None = None) -> tuple[list[dict], dict]:
    """E10 with a LocalBackend; returns (rows, extra) with the report's tables (``_tables``)."""
    if getattr(backend, "name", "") != "local":
        raise BadRequest("E10 keeps its models in one process: run it with --local", field="experiments")
    from reach.shared.body.sim import Sim
    from reach.shared.planning.reach_planner import ReachPlanner

    def planner_of(model):
        return ReachPlanner(model, cfg.task.dt)

    say = progress or (lambda stage, done, total: None)
    ccfg = config.override(cfg, exp.fixed)
    seed = cfg.babble.seed
    checkpoints = sorted({0, *(int(c) for c in exp.conditions if not isinstance(c, str))})
    tr_name, train = backend.dataset("train", exp.train, exp.starts, seed)
    _, test = backend.dataset("test", exp.test, exp.starts, cfg.babble.test_seed)
    _, val = backend.dataset("test", min(cfg.eval.validation_goals, exp.test), exp.starts, cfg.babble.validation_seed)
    q_starts = babble.start_poses(cfg, exp.starts)  # postures: the same on both arms
    q_test, q_val = q_starts[test.start_id], q_starts[val.start_id]
    base = backend.learn(ccfg, tr_name).model  # the configured tau_D
    gcfg = growth.grown(ccfg, SCALE)
    sim_0, sim_g = Sim(ccfg), Sim(gcfg)
    say(f"{exp.name} babbling on the grown arm", 0, 1)
    batches = _batches(gcfg, sim_g, seed, exp.train, checkpoints, q_starts)
    say(f"{exp.name} choosing the short tau_D on the validation goals", 0, 1)
    short, choice = choose_short_tau(planner_of, base, train, batches, ccfg, gcfg, sim_g, val.goal, q_val,
                                     checkpoints, exp.name)
    taus = {"decay": ccfg.bundle.tau_D, "no-decay": math.inf, "short-decay": short}
    rows: list[dict] = []
    stats: dict[str, list[dict]] = {}
    before: dict[str, float] = {}
    for i, arm in enumerate(ARMS):
        say(f"{exp.name} {arm}", i, len(ARMS))
        acfg = growth.with_tau(ccfg, taus[arm])
        model = base if taus[arm] == ccfg.bundle.tau_D else growth.rebundled(base, train, acfg)
        ref = growth.reaches(planner_of(model), ccfg, sim_0, test.goal, q_test, exp.name, BEFORE, arm)
        for x in ref:
            if emit:
                emit(x, {})
        before[arm] = growth.median_cm(ref)
        r, st = curve(planner_of, model, batches, acfg, gcfg, sim_g, test.goal, q_test, checkpoints, exp.name, arm,
                      emit)
        rows += ref + r
        stats[arm] = st
    say(exp.name, len(ARMS), len(ARMS))
    # the map's view of each body: its last pre-growth episodes, and the grown arm's first and last batch
    last = train.subset(np.arange(max(0, train.n_episodes - len(batches[-1].offsets) + 1), train.n_episodes))
    seen = [["the Meka's arm, last training episodes", last.n_episodes, round(growth.map_hand_error_cm(base, last), 4)],
            ["the grown arm, first batch", batches[0].n_episodes, round(growth.map_hand_error_cm(base, batches[0]), 4)],
            ["the grown arm, last batch", batches[-1].n_episodes, round(growth.map_hand_error_cm(base, batches[-1]), 4)]]
    return rows, {"_tables": tables(taus, before, stats, choice, checkpoints, rows) + [dict(
        caption="What the fixed map can represent: median distance between the sensed hand and the decoded hand "
                "of the winning neuron (every 5th sample); the goal image of a target is built on those decoded hands",
        columns=["babbling", "episodes", "median hand error (cm)"], rows=seen)]}


def _cells(rows: list[dict], cond: str, arm: str) -> tuple[float, float, float]:
    """Median and mean distance (cm; failed plans: inf, left out of the mean) and reached fraction."""
    r = [x for x in rows if x["condition"] == cond and x["method"] == arm]
    d = np.array([x["distance_m"] if x.get("distance_m") is not None else np.inf for x in r])
    return (100 * float(np.median(d)), 100 * float(np.mean(d[np.isfinite(d)])),
            float(np.mean([bool(x.get("reached")) for x in r])))


def tables(taus: dict, before: dict, stats: dict, choice: list, checkpoints: list[int], rows: list[dict]) -> list[dict]:
    """The report's tables: the curve (medians, means, reached, synapses), recovery, the choice."""
    cols, body = ["episodes since growth"], []
    for arm in ARMS:
        cols += [f"{arm} median (cm)", f"{arm} mean (cm)", f"{arm} reached", f"{arm} synapses"]
    ref = [BEFORE]
    for arm in ARMS:
        m, mu, re = _cells(rows, BEFORE, arm)
        ref += [round(m, 4), round(mu, 4), round(re, 4), stats[arm][0]["synapses"]]
    body.append(ref)
    for i, n in enumerate(checkpoints):
        line: list[Any] = [n]
        for arm in ARMS:
            m, mu, re = _cells(rows, label(n), arm)
            line += [round(m, 4), round(mu, 4), round(re, 4), stats[arm][i]["synapses"]]
        body.append(line)
    rec = []
    for arm in ARMS:
        st = stats[arm]
        meds = [s["median_cm"] for s in st]
        got = growth.recovery(checkpoints, meds, before[arm], TOLERANCE)
        rec.append([arm, "inf" if math.isinf(taus[arm]) else taus[arm], round(before[arm], 4), round(meds[0], 4), round(min(meds), 4), round(meds[-1], 4),
                    "not within the budget" if got is None else got, st[-1]["kept"], st[-1]["new"], st[-1]["gone"]])
    return [
        dict(caption="Growth: the default planner after the forearm grew 10 %, per checkpoint (episodes babbled on "
                     "the grown arm; 0 = just grown) and arm; before growth: the same model on the Meka's arm; "
                     "synapses: the nonzeros of B", columns=cols, rows=body),
        dict(caption=f"Recovery (rule fixed before the run: the first checkpoint whose median is within "
                     f"{TOLERANCE:.0%} of the arm's median before growth) and what online learning did to B by the "
                     "last checkpoint (synapses kept from before growth, new, gone)",
             columns=["arm", "tau_D (s)", "median before (cm)", "median just grown (cm)", "best median after (cm)",
                      "last median (cm)", "recovered at (episodes)", "kept", "new", "gone"], rows=rec),
        dict(caption="The short tau_D, chosen on the validation goals (seed babble.validation_seed): mean of the "
                     "medians after growth, then the median (cm) at each checkpoint",
             columns=["tau_D (s)", "mean median after growth (cm)", *(label(n) for n in checkpoints)], rows=choice),
    ]


def readme_table(report: dict) -> str:
    """The README's E10 table from a report.json (its dict): per checkpoint and arm the median /
    mean distance (cm) and the plans that reached, then each arm's recovery; the README holds
    this text exactly (tests/unit/test_growth_experiment.py)."""
    from reach.services.evaluator.markdown import fmt, pct
    curve_t, rec_t = report["experiments"]["E10"]["tables"][:2]
    cols, rc = curve_t["columns"], rec_t["columns"]
    rec = {r[0]: r for r in rec_t["rows"]}
    tau = {a: rec[a][rc.index("tau_D (s)")] for a in ARMS}
    head = "| episodes since growth | " + " | ".join(
        f"{a} (tau_D {t if isinstance(t, str) else fmt(t)} s): median / mean cm, reached" for a, t in tau.items()) + " |"
    lines = [head, "|" + "---|" * (len(ARMS) + 1)]
    for r in curve_t["rows"]:
        cells = []
        for a in ARMS:
            m, mu, re = (r[cols.index(f"{a} {k}")] for k in ("median (cm)", "mean (cm)", "reached"))
            cells.append(f"{fmt(m)} / {fmt(mu)}, {pct(re)}")
        lines.append(f"| {r[0]} | " + " | ".join(cells) + " |")
    lines.append("| recovered at (episodes) | " + " | ".join(
        str(rec[a][rc.index("recovered at (episodes)")]) for a in ARMS) + " |")
    return "\n".join(lines)
