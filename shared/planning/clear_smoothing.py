"""Smoothing a path around obstacles no wider than the map finds clear.

Default mode smooths the joint path through the fired neurons (a Gaussian along the path,
time_law.smooth_path) because the decoder's and the grid's jitter dominate the jerk. Around an
obstacle the smoothed path cuts the corners the neurons went around: on E8's validation pairs
(seed 1001) 6 of planner-arm's 10 collisions in 1373 plans touched in the smoothed commands alone
(docs/benchmarks.md, section collision_causes_error_ladder_more, an earlier machine's models). A
smoothed path whose straight steps the map sees leave clear
territory (entry.path_is_clear against the plan's own inhibited neurons) is smoothed again with
half and a quarter of the width, and the first that passes is executed; none passing, the path
through the neurons unsmoothed (docs/benchmarks.md, section obstacle_smoothing_error_ladder:
collided 55 -> 43 and successes 1447 -> 1458 for planner-arm, 184 -> 171 and 1129 -> 1142 for
planner). No forward kinematics: what is clear is the map's prediction (the nearest remembered
posture every entry.STEP_RAD).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from reach.shared.planning.time_law import smooth_path

NARROWING = (1.0, 0.5, 0.25)  # the widths tried, as shares of plan.smooth_sigma, widest first


def clear_smoothed(q_path: np.ndarray, sigma: float, lo: np.ndarray, hi: np.ndarray,
                   is_clear: Callable[[np.ndarray], bool]) -> tuple[np.ndarray, float]:
    """(the path to execute (L, 5) rad, the width it was smoothed with in neurons, 0: not
    smoothed): q_path (L, 5) rad, the path through the neurons (start first), smoothed with
    sigma x each of NARROWING in turn and clipped to the joint limits lo, hi (5,) rad; the first
    whose steps ``is_clear`` accepts ((L, 5) -> bool), else q_path clipped."""
    if len(q_path) < 3 or sigma <= 0:  # nothing to smooth (smooth_path leaves it as it is)
        return np.clip(q_path, lo, hi), 0.0
    for share in NARROWING:
        s = float(sigma) * share
        q = np.clip(smooth_path(q_path, s), lo, hi)
        if is_clear(q):
            return q, s
    return np.clip(q_path, lo, hi), 0.0
