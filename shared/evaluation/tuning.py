"""Choosing parameters on the validation goals (issue 10, defect 3): a documented, fixed
procedure. Pure: the caller gives the score of a setting (median end-effector distance in cm on
the validation goals of ``babble.validation_seed``); nothing here sees a test goal.

Procedure (``one_at_a_time``): start from the current settings; for each parameter in turn (in
the grid's order) score every value of its grid with the others held at the current choice and
keep the value with the lowest score (ties: the current value, then the first in grid order);
one pass. It is a coordinate search, not a full grid: cheap (sum, not product, of the grid sizes)
and stated as such in the record it returns.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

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
                                                 "smooth_sigma, chosen on goals of this seed)"),
            dict(seed=int(test_seed), role="test goals: every reported number; never looked at while choosing")]
