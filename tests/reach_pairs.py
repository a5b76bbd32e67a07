"""The closed-loop protocol's random (start pose, arc target) pairs, shared by the learned-map
property tests and benchmarks/bench_closed_loop.py (same seed, same draws)."""

from __future__ import annotations

import numpy as np

from reach.shared.babbling import task
from reach.shared.planning import goals
from reach.shared.planning.reach_planner import ReachPlanner


def draw_pairs(cfg, rp: ReachPlanner, n: int, seed: int) -> list[tuple[int, np.ndarray, np.ndarray, int]]:
    rng = np.random.default_rng(seed)
    t, sdeg = cfg.task, task.start_degs(cfg, 8)
    out = []
    while len(out) < n:
        s0, s1 = (int(x) for x in rng.integers(8, size=2))
        d1, d2 = rng.uniform(t.arc_deg_min, t.arc_deg_max, size=2)
        if abs(d2 - d1) < 20 or abs(d1 - sdeg[s0]) < 15 or s0 == s1:
            continue
        g1, g2 = task.arc_point(cfg, d1), task.arc_point(cfg, d2)
        try:
            rp.goal_of_target(g1, cfg.plan)
            rp.goal_of_target(g2, cfg.plan)
        except goals.Unreachable:
            continue
        out.append((s0, g1, g2, s1))
    return out


def box_on_path(hand: np.ndarray) -> np.ndarray:
    """The point (3,) half way along a hand path (T, 3) by arc length: where the obstacle tests
    put a box on a free reach's path."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(hand, axis=0), axis=1))]
    k = int(np.searchsorted(s, s[-1] / 2))
    return hand[min(k, len(hand) - 1)]
