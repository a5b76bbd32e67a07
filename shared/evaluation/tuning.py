"""Choosing parameters on the validation goals (issue 10, defect 3): a documented, fixed
procedure. Pure: the caller gives the score of a setting (median end-effector distance in cm on
the validation goals of ``babble.validation_seed``); nothing here sees a test goal.

Procedure (``one_at_a_time``): start from the current settings; for each parameter in turn (in
the grid's order) score every value of its grid with the others held at the current choice and
keep the value with the lowest score (ties: the current value, then the first in grid order);
one pass. It is a coordinate search, not a full grid: cheap (sum, not product, of the grid sizes)
and stated as such in the record it returns.

The obstacle experiment's plan.hand_clearance (``clearance_choice``, issue 13) is one parameter
on a grid, scored by the share of validation reaches around the E8 scenes that succeed (the plan
reached its goal group, the executed reach touched no obstacle, it ended within 2 cm): highest
share, ties to the smaller clearance.
"""

from __future__ import annotations

import itertools

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

# The default planning mode's parameters chosen this way, and their grids (m, waves, neurons,
# neurons). The current defaults are in every grid.
PLAN_GRID: dict[str, tuple] = {
    "goal_radius": (0.005, 0.01, 0.02),
    "goal_seed_waves": (3, 8, 16, 32),
    "start_group": (1, 4, 16, 32),
    "smooth_sigma": (0.5, 1.0, 2.0, 4.0),
}

# Corrective submovements' parameters ([correct], shared/planning/corrections.py): neurons in the
# local forward model, submovements after the main move. Scored by the mean end-effector distance
# (cm) after the corrections over the validation goals the planner planned for (the median is at
# the oracle's level for every setting; the tail is what differs). Not duration_s: the end of a
# minimum-jerk submovement does not depend on it (0.3, 0.5 and 1.0 s ended alike on the
# eight-start model), only its jerk and time do, which this score does not see.
CORRECT_GRID: dict[str, tuple] = {
    "k": (256, 1024, 4096),
    "budget": (3, 5, 8),
    "backtrack": (0, 1, 2, 3),
}


def one_at_a_time(base: Mapping[str, Any], grid: Mapping[str, Sequence[Any]],
                  score: Callable[[dict[str, Any]], float]) -> dict[str, Any]:
    """The choice by the module's procedure. base: the current settings (every grid key in it);
    grid: parameter -> values to try; score: settings -> a number to minimise (NaN counts as
    worst). Returns ``{"choice": {param: value}, "score": best score, "trials": [{"settings",
    "score"}, ...] in the order tried, "procedure": "one-at-a-time, one pass"}``; each distinct
    setting is scored once."""
    cur = dict(base)
    missing = [k for k in grid if k not in cur]
    if missing:
        raise ValueError(f"one_at_a_time: no current value for {missing}")
    seen: dict[tuple, float] = {}
    trials: list[dict] = []

    def at(settings: dict[str, Any]) -> float:
        key = tuple(sorted(settings.items()))
        if key not in seen:
            v = float(score(dict(settings)))
            seen[key] = v if v == v else float("inf")
            trials.append(dict(settings=dict(settings), score=v))
        return seen[key]

    best = at(cur)
    for name, values in grid.items():
        for v in values:
            if v == cur[name]:
                continue
            trial = {**cur, name: v}
            s = at(trial)
            if s < best:
                best, cur = s, trial
    return dict(choice={k: cur[k] for k in grid}, score=best, trials=trials, procedure="one-at-a-time, one pass")


def seed_roles(train_seed: int, validation_seed: int, test_seed: int) -> list[dict[str, Any]]:
    """Which seed served what, for the report: [{"seed", "role"}, ...]."""
    return [dict(seed=int(train_seed), role="training babbling (the data every model and inverse model learns from)"),
            dict(seed=int(validation_seed), role="validation goals: every parameter choice (LWLR k and bandwidth per "
                                                 "model; the default mode's goal_radius, goal_seed_waves, start_group, "
                                                 "smooth_sigma; the obstacle experiment's plan.hand_clearance; chosen "
                                                 "on goals of this seed)"),
            dict(seed=int(test_seed), role="test goals: every reported number; never looked at while choosing")]


# The obstacle experiment's plan.hand_clearance (m; shared/planning/inhibition.py grows each
# obstacle by it), scored by ``clearance_choice`` below on the validation goals. 0 is the
# configured default, 0.03 the value E8 used before it was chosen here.
CLEARANCE_GRID: tuple[float, ...] = (0.0, 0.01, 0.02, 0.03, 0.05, 0.08)
SUCCESS_END_M = 0.02  # m: an obstacle reach's end distance within this counts as a success


def obstacle_success(rec: Mapping[str, Any], end_m: float = SUCCESS_END_M) -> bool:
    """One obstacle reach a success: the planner made a plan that reached its goal group
    (``reached``), its execution in the sim with the scene had no arm-obstacle contact
    (``collided`` False; None, no execution, is no success) and ended within ``end_m`` m of the
    goal (``distance_m``)."""
    d = rec.get("distance_m")
    return bool(rec.get("reached")) and rec.get("collided") is False and d is not None and float(d) <= end_m


def _shares(rs: Sequence[Mapping[str, Any]], end_m: float) -> dict[str, float | None]:
    """success, collided (of the executed reaches; None: none executed) and reached shares of rs."""
    ran = [r for r in rs if r.get("collided") is not None]
    return dict(success=float(np.mean([obstacle_success(r, end_m) for r in rs])),
                collided=float(np.mean([bool(r["collided"]) for r in ran])) if ran else None,
                reached=float(np.mean([bool(r.get("reached")) for r in rs])))


def _first_best(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """The trial with the highest success, the earliest on a tie (float noise rounded off)."""
    best = trials[0]
    for t in trials[1:]:
        if round(t["success"], 9) > round(best["success"], 9):
            best = t
    return best


def clearance_choice(records: Sequence[Mapping[str, Any]], end_m: float = SUCCESS_END_M) -> dict[str, Any]:
    """The choice of plan.hand_clearance from the validation reaches ``records`` (each with
    ``clearance`` m, ``scene`` and obstacle_success's fields): the clearance with the highest
    share of successes over all its reaches (every scene pooled), ties to the smaller clearance
    (less inflation keeps more of the map). Returns ``{"choice", "score" (its share),
    "trials": [{"clearance", "n", "success", "collided", "reached"} (shares, 0..1) per clearance,
    ascending], "procedure"}``."""
    by: dict[float, list] = {}
    for r in records:
        by.setdefault(float(r["clearance"]), []).append(r)
    if not by:
        raise ValueError("clearance_choice: no records")
    trials = [dict(clearance=c, n=len(by[c]), **_shares(by[c], end_m)) for c in sorted(by)]
    best = _first_best(trials)  # ascending: a tie keeps the smaller clearance
    return dict(choice=best["clearance"], score=best["success"], trials=trials,
                procedure=f"highest share of successes (reached, no contact, end within {100 * end_m:g} cm), "
                          "ties to the smaller clearance")


def ladder_outcome(records: Sequence[Mapping[str, Any]], ladder: Sequence[float]) -> list[Mapping[str, Any]]:
    """What plan.clearance_ladder = ladder[:-1] with plan.hand_clearance = ladder[-1] (descending,
    m) does on each (scene, pair) of ``records`` (one reach record per scene, pair and clearance
    of the ladder, planned with plan.entry = none; with a "seed", per seed's model): the record of its first clearance whose plan
    reached, else the last one's. Exact for the ladder's first pass, not a model of it: plans and
    executions are deterministic, and ReachPlanner.plan returns the first plan of the ladder
    that reaches without the entry move; only where none does, it tries the rungs again with
    the entry (plan.entry = nearest), which these records leave out."""
    by = {(r.get("seed", 0), r["scene"], r["pair"], float(r["clearance"])): r for r in records}
    out = []
    for seed, scene, pair in sorted({(r.get("seed", 0), r["scene"], r["pair"]) for r in records}):
        tries = [by[(seed, scene, pair, float(c))] for c in ladder]
        out.append(next((r for r in tries if r.get("reached")), tries[-1]))
    return out


def ladder_choice(records: Sequence[Mapping[str, Any]], grid: Sequence[float], max_steps: int = 3,
                  end_m: float = SUCCESS_END_M) -> dict[str, Any]:
    """The clearance ladder with the highest share of successes (obstacle_success, every scene
    pooled) among the descending ladders of 1 .. ``max_steps`` clearances of ``grid`` (a ladder
    of one is a plain plan.hand_clearance), from the per-clearance validation records; ties to
    the shorter ladder, then to the one listed first (larger clearances first). Returns
    ``{"choice": [c, ...] descending, "score", "trials": [{"ladder", "success", "collided",
    "reached"}], "procedure"}``."""
    desc = sorted({float(c) for c in grid}, reverse=True)
    trials = []
    for k in range(1, max_steps + 1):
        for lad in itertools.combinations(desc, k):
            trials.append(dict(ladder=list(lad), **_shares(ladder_outcome(records, lad), end_m)))
    best = _first_best(trials)  # shorter ladders first: a tie keeps the shorter
    return dict(choice=best["ladder"], score=best["success"], trials=trials,
                procedure=f"highest share of successes over descending ladders of 1-{max_steps} clearances of "
                          "the grid (the first clearance whose plan reaches is used), ties to the shorter ladder")


def ladder_settings(ladder: Sequence[float]) -> list[str]:
    """The overrides that apply a ladder (descending): plan.hand_clearance its last, smallest
    clearance, plan.clearance_ladder the others."""
    lad = [float(c) for c in ladder]
    return [f"plan.hand_clearance={lad[-1]}", f"plan.clearance_ladder=[{','.join(repr(c) for c in lad[:-1])}]"]


def error_settings(error: Sequence[float]) -> str:
    """The --set override of an error ladder (multiples of the body error): plan.error_ladder."""
    return f"plan.error_ladder=[{','.join(repr(float(k)) for k in error)}]"


# plan.error_ladder candidates (multiples of each neuron's body error, tried largest first before 0;
# shared/learning/body_error.py), shortest first: () is the planner without it. 0.35 and 0.75 joined
# after a first look at the validation pairs (docs/measurements/hand_clearance.md, "The body error")
ERROR_GRID: tuple[tuple[float, ...], ...] = ((), (0.25,), (0.35,), (0.5,), (0.75,), (1.0,), (0.5, 0.25), (1.0, 0.5))
SUCCESS_SLACK = 0.01  # error_choice: a ladder within this share of the best success counts as as good


def error_choice(records: Sequence[Mapping[str, Any]], end_m: float = SUCCESS_END_M,
                 slack: float = SUCCESS_SLACK) -> dict[str, Any]:
    """The choice of plan.error_ladder from validation reaches ``records`` (each with
    ``error_ladder`` (list), ``scene`` and obstacle_success's fields), every scene pooled: among
    the ladders whose share of successes is within ``slack`` of the best one's, the one whose
    executed reaches collided least; ties to the one listed first (the candidates come shortest
    first). Why not the successes alone: the ladder exists to cut the collisions the map's
    prediction error causes (the obstacle issue's first goal), and success moves by a reach or
    two between ladders on 300 reaches. Returns ``{"choice", "score" (its success share),
    "trials": [{"error_ladder", "n", "success", "collided", "reached"}], "procedure"}``."""
    by: dict[tuple[float, ...], list] = {}
    for r in records:
        by.setdefault(tuple(float(k) for k in r["error_ladder"]), []).append(r)
    if not by:
        raise ValueError("error_choice: no records")
    trials = [dict(error_ladder=list(k), n=len(v), **_shares(v, end_m)) for k, v in by.items()]
    top = max(round(t["success"], 9) for t in trials)
    near = [t for t in trials if round(t["success"], 9) >= round(top - slack, 9)]
    best = near[0]
    for t in near[1:]:
        if t["collided"] is not None and (best["collided"] is None or round(t["collided"], 9) < round(best["collided"], 9)):
            best = t
    return dict(choice=best["error_ladder"], score=best["success"], trials=trials,
                procedure=f"fewest collided among the error ladders within {slack:.0%} of the highest share of "
                          f"successes (reached, no contact, end within {100 * end_m:g} cm), ties to the one listed "
                          "first (shorter)")
