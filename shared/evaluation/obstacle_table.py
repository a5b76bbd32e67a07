"""The obstacle experiment's numbers: what a reach record adds in a scene, and the table per
scene x method with the planning-time ratio. Pure; no I/O.

A record of the obstacle experiment is scoring.score's record plus: ``contacts`` (control steps
of the execution with an arm-obstacle contact), ``collided`` (contacts > 0), ``contact_links``,
``max_penetration_m``, ``path_length_q`` (rad, the length of the executed commands' joint path,
sum of ||q_{k+1} - q_k||), ``plan_ms`` (the method's planning time, None for oracle and replay:
they do not plan) and ``pair`` (the start/goal pair's index, the same for every method).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from reach.shared.evaluation.tables import as_float

COLUMNS = ["scene", "method", "n", "collided %", "reached %", "end dist median (cm)", "path length q median (rad)",
           "phys. jerk median (rad/s³)", "plan median (ms)"]


def joint_path_length(q: np.ndarray) -> float:
    """Length (rad) of a joint path q (T, 5): sum over k of ||q_{k+1} - q_k||."""
    q = np.asarray(q, float)
    return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()) if len(q) > 1 else 0.0


def contact_fields(ex: dict, cmd: np.ndarray, plan_ms: float | None, pair: int) -> dict:
    """The fields a record adds in a scene, from the execution ``ex`` (with its contact report)
    and the commands (T, 10) sent."""
    c = int(ex.get("contacts", 0))
    return dict(contacts=c, collided=c > 0, contact_links=list(ex.get("contact_links", [])),
                max_penetration_m=float(ex.get("max_penetration_m", 0.0)),
                path_length_q=joint_path_length(np.asarray(cmd)[:, :5]),
                plan_ms=None if plan_ms is None else float(plan_ms), pair=int(pair))


def _median(rows: list[dict], key: str, scale: float = 1.0) -> float | None:
    v = np.array([as_float(r.get(key)) * scale for r in rows], float)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else None


def _pct(flags: list) -> float | None:
    flags = [bool(f) for f in flags if f is not None]
    return 100.0 * float(np.mean(flags)) if flags else None


def cell(rows: list[dict]) -> dict:
    """One scene x method: n, collided % (of the executed reaches), reached % (of the records that
    say), medians of end distance (cm), joint path length (rad), physical jerk, plan time (ms)."""
    ran = [r for r in rows if r.get("distance_m") is not None]
    return dict(n=len(rows), collided_pct=_pct([r.get("collided") for r in ran]),
                reached_pct=_pct([r.get("reached") for r in rows]),
                distance_cm=_median(ran, "distance_m", 100.0), path_length_q=_median(ran, "path_length_q"),
                physical_jerk=_median(ran, "physical_jerk"), plan_ms=_median(rows, "plan_ms"))


# the planner goals on those pairs: collided % at most, reached % at least, median end
# distance (cm) at most; and the planning-time ratio against rrtconnect's whole pipeline
GOALS = dict(collided=2.0, reached=90.0, end_cm=1.5, time_ratio=10.0)


def goals_check(rows: list[dict], method: str = "planner") -> dict:
    """The issue's planner goals on the pairs for which rrtconnect found a path (and executed it
    without contact): ``method``'s collided % and reached % there, its median end distance
    (cm), and n."""
    ok = {r["pair"] for r in rows if r["method"] == "rrtconnect" and r.get("reached") and not r.get("collided")}
    pl = [r for r in rows if r["method"] == method and r["pair"] in ok]
    c = cell(pl)
    return dict(n=len(pl), collided_pct=c["collided_pct"], reached_pct=c["reached_pct"], distance_cm=c["distance_cm"])


def time_ratio(rows: list[dict], method: str = "planner") -> float | None:
    """Median rrtconnect plan time / median ``method`` plan time over the pairs both planned."""
    t = {(r["method"], r["pair"]): r.get("plan_ms") for r in rows if r.get("plan_ms") is not None}
    both = sorted({p for m, p in t if m == method} & {p for m, p in t if m == "rrtconnect"})
    if not both:
        return None
    pl = np.median([t[(method, p)] for p in both])
    return float(np.median([t[("rrtconnect", p)] for p in both]) / pl) if pl > 0 else None


def table(rows: list[dict], scenes: Sequence[str], methods: Sequence[str]) -> list[list]:
    """The report rows [scene, method, n, collided %, reached %, ...] (see COLUMNS)."""
    out = []
    for s in scenes:
        rs = [r for r in rows if r["condition"] == s]
        for m in methods:
            mr = [r for r in rs if r["method"] == m]
            if not mr:
                continue
            c = cell(mr)
            out.append([s, m, c["n"], *(_cell(c[k]) for k in ("collided_pct", "reached_pct", "distance_cm",
                                                              "path_length_q", "physical_jerk", "plan_ms"))])
    return out


def ratio_table(rows: list[dict], scenes: Sequence[str], planners: Sequence[str] = ("planner",)) -> list[list]:
    """[scene, planner, pairs, rrtconnect / planner median plan time, the planner's collided % /
    reached % / median end distance on the pairs rrtconnect solved without contact], a row per
    scene and learned planner (``planners``: the methods that ran)."""
    out = []
    for s in scenes:
        rs = [r for r in rows if r["condition"] == s]
        for m in planners:
            if not any(r["method"] == m for r in rs):
                continue
            g = goals_check(rs, m)
            out.append([s, m, len({r["pair"] for r in rs}), _cell(time_ratio(rs, m)), g["n"], _cell(g["collided_pct"]),
                        _cell(g["reached_pct"]), _cell(g["distance_cm"])])
    return out


RATIO_COLUMNS = ["scene", "planner", "pairs", "plan time rrtconnect / planner (median)", "rrtconnect solved",
                 "planner collided % there", "planner reached % there", "planner end dist median there (cm)"]


def links_table(rows: list[dict], scenes: Sequence[str], methods: Sequence[str]) -> list[list]:
    """[scene, method, collided reaches, each arm body's share of them (%), most first]: which
    link touched the obstacle (a reach may touch with several)."""
    out = []
    for s in scenes:
        for m in methods:
            hit = [r for r in rows if r["condition"] == s and r["method"] == m and r.get("collided")]
            if not hit:
                continue
            names = sorted({b for r in hit for b in r.get("contact_links", [])})
            share = {b: 100.0 * sum(b in r.get("contact_links", []) for r in hit) / len(hit) for b in names}
            text = ", ".join(f"{b} {share[b]:.0f}" for b in sorted(names, key=lambda b: -share[b]))
            out.append([s, m, len(hit), text])
    return out


LINKS_COLUMNS = ["scene", "method", "collided", "links that touched, % of the collided reaches"]


def _cell(v: float | None) -> float | str:
    """A table cell: the value rounded to 3 decimals, "–" where there is none (oracle and replay
    do not plan; nothing ran)."""
    return "–" if v is None else round(float(v), 3)
