"""Trend verdicts: does a metric move across the ordered conditions of an experiment the way the
paper reports? Pure functions on numpy arrays, no I/O.

The rule that turns numbers into a direction is fixed here (``ALPHA``, ``FLAT_REL``) and stated
in the report; it is not tuned to any result:

- *flat*: a Kruskal-Wallis test over the conditions gives p >= ALPHA, or the medians spread
  less than FLAT_REL of the largest (in absolute value);
- otherwise *decreasing* / *increasing* by the sign of last - first median (reported monotonic
  or not), or *non-monotonic* when the first and last medians are equal.

The paper's expectation per metric (``expect``): "decreasing", "increasing", "flat",
``{"lowest": cond}``, ``{"highest": cond}`` or ``{"order": [c1, c2, ...]}`` (medians ascending
along that order). A verdict compares the two: "agrees" | "disagrees" | "no expectation" |
"no data".
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from scipy import stats

from reach.shared.errors import BadRequest

ALPHA = 0.05  # Kruskal-Wallis level below which the conditions differ
FLAT_REL = 0.10  # medians spread less than this fraction of the largest: "flat"
LEARNED = ("planner", "faithful", "faithful-group", "weighted")  # the methods whose trends are compared with the paper's
# metric key -> (row field of a result record, scale to the reported unit, unit, label)
METRICS = {
    "distance": ("distance_m", 100.0, "cm", "end-effector distance"),
    "jerk": ("norm_jerk", 1.0, "", "norm jerk"),
    # the paper's per-neuron norm jerk of the planned path (learned planners only)
    "path_jerk": ("path_jerk", 1.0, "", "per-neuron path norm jerk"),
}


def classify(samples: list[np.ndarray]) -> dict:
    """Direction of the medians across the ordered conditions, by the fixed rule (module docstring).

    samples: one 1-D array of finite values per condition, in the conditions' order (at least
    two), any unit. Returns medians (per condition, that unit), kruskal_p, spread_rel (max - min
    of the medians over the largest |median|), change_rel ((last - first) / |first|, NaN when
    the first median is 0), direction and monotonic (every step in the direction's sense).
    """
    med = np.array([np.median(s) for s in samples])
    try:
        p = float(stats.kruskal(*samples).pvalue)
    except ValueError:  # all values identical
        p = 1.0
    if not math.isfinite(p):
        p = 1.0
    top = float(np.max(np.abs(med)))
    spread = float((med.max() - med.min()) / top) if top > 0 else 0.0
    steps = np.diff(med)
    mono_dec, mono_inc = bool(np.all(steps <= 0)), bool(np.all(steps >= 0))
    change = float((med[-1] - med[0]) / abs(med[0])) if med[0] != 0 else float("nan")
    if p >= ALPHA or spread < FLAT_REL:
        direction = "flat"
    elif med[-1] < med[0]:
        direction = "decreasing"
    elif med[-1] > med[0]:
        direction = "increasing"
    else:
        direction = "non-monotonic"
    monotonic = (direction == "decreasing" and mono_dec) or (direction == "increasing" and mono_inc)
    return dict(medians=med.tolist(), kruskal_p=p, spread_rel=spread, change_rel=change,
                direction=direction, monotonic=bool(monotonic))


# Variables whose conditions have no order (E6's test sets): no increasing / decreasing there,
# only whether the conditions differ (see :func:`unordered`).
UNORDERED = frozenset({"test_set", "scene"})  # E6 test sets, E8 obstacle scenes


def unordered(t: dict) -> dict:
    """A trend of :func:`trend` over conditions without an order: direction "differs" where the
    rule would give a direction (Kruskal-Wallis p < ALPHA and a spread of the medians of at
    least FLAT_REL), else "flat"; monotonic and change_rel do not apply (None). The medians,
    the p-value and the spread stay as computed."""
    if t.get("direction") is None:
        return t
    differs = t["kruskal_p"] < ALPHA and t["spread_rel"] >= FLAT_REL
    out = dict(t, direction="differs" if differs else "flat", monotonic=None, change_rel=None, ordered=False)
    return out


def expect_text(expect: Any) -> str:
    """The paper's expectation in words ("decreasing", "lowest at phi=3", "–" for none)."""
    if expect is None:
        return "–"
    if isinstance(expect, str):
        return expect
    if "order" in expect:
        return "ascending along " + " < ".join(map(str, expect["order"]))
    if "lowest" in expect:
        return f"lowest at {expect['lowest']}"
    if "highest" in expect:
        return f"highest at {expect['highest']}"
    return json.dumps(expect)


def verdict(expect: Any, obs: dict, conds: list[str]) -> str:
    """'agrees' | 'disagrees' | 'no expectation' | 'no data' for the observation ``obs`` of
    :func:`classify` over the conditions ``conds``. Raises BadRequest for an unreadable expect."""
    if obs.get("direction") is None:
        return "no data"
    if expect is None:
        return "no expectation"
    d, med = obs["direction"], dict(zip(conds, obs["medians"]))
    if isinstance(expect, str):
        if expect not in ("decreasing", "increasing", "flat"):
            raise BadRequest(f"expect: unknown direction {expect!r}", field="expect")
        return "agrees" if d == expect else "disagrees"
    if d == "flat":
        return "disagrees"
    if "order" in expect:
        order = [str(c) for c in expect["order"]]
        if any(c not in med for c in order):
            return "no data"
        vals = [med[c] for c in order]
        return "agrees" if all(a < b for a, b in zip(vals, vals[1:])) else "disagrees"
    if "lowest" in expect or "highest" in expect:
        c = str(expect.get("lowest", expect.get("highest")))
        if c not in med:
            return "no data"
        pick = min if "lowest" in expect else max
        return "agrees" if pick(med, key=med.get) == c else "disagrees"
    raise BadRequest(f"expect: cannot read {expect!r}", field="expect")


def trend(metric: str, method: str, conds: list[str], cells: dict[str, np.ndarray], expect: Any) -> dict:
    """The trend of one metric of one method across the conditions ``conds`` (in order).

    cells: condition -> (n,) values of that metric in the reported unit (``METRICS``), NaN for a
    missing value; a condition absent or without a finite value is left out. Returns metric,
    method, conditions (those used), expect, expect_text, then :func:`classify`'s fields and the
    verdict; with fewer than two usable conditions direction None and verdict "no data".
    """
    use = [c for c in conds if cells.get(c) is not None and np.isfinite(cells[c]).any()]
    out: dict[str, Any] = dict(metric=metric, method=method, conditions=use, expect=expect,
                               expect_text=expect_text(expect))
    if len(use) < 2:
        out.update(direction=None, verdict="no data")
        return out
    samples = [cells[c][np.isfinite(cells[c])] for c in use]
    obs = classify(samples)
    out.update(obs)
    out["verdict"] = verdict(expect, obs, use)
    return out
