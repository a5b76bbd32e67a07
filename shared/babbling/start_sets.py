"""Start poses off the babbled ones, for testing where a learned reacher should win (issue 11).

Two test-set kinds start away from every babbled start:

- ``jittered``: E6's held-out starts (midway between two babbled starts) with every joint moved
  by a uniform offset in +-``eval.start_jitter_rad``;
- ``pushed``: a babbled start whose three shoulder joints were pushed by a uniform offset in
  +-``eval.push_rad`` each (elbow and wrist as they were), as an arm knocked off its rest pose.

Each episode's offset is drawn from its own generator ``default_rng([seed, id, 1])``, apart from
the generator of its goal (``default_rng([seed, id])``), so a jittered set draws the held-out
set's goals of the same seed and a pushed set the test set's (but for the few that IK cannot
reach from the moved start and redraws). Offsets are
clipped to the joint limits less ``MARGIN``. Pure: the evaluator recomputes the same starts.
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import arm
from reach.shared.config import Config

PERTURBED = ("jittered", "pushed")
SHOULDER = slice(0, 3)  # J0..J2: the shoulder's three joints
MARGIN = 0.02  # rad kept from each joint limit


def base_kind(kind: str) -> str:
    """The kind whose start poses a perturbed kind starts from ("heldout" or "test")."""
    return {"jittered": "heldout", "pushed": "test"}.get(kind, kind)


def perturb(cfg: Config, kind: str, seed: int, ids: list[int] | np.ndarray, q0: np.ndarray) -> np.ndarray:
    """The start poses (k, 5) rad of episodes ``ids`` (k,) of a ``kind`` set, from their base
    start poses q0 (k, 5) rad; q0 itself (a copy) for a kind that is not perturbed."""
    q = np.array(q0, np.float64, copy=True).reshape(-1, arm.N_ACTIVE)
    if kind not in PERTURBED:
        return q
    lo, hi = arm.LIMITS[:arm.N_ACTIVE, 0] + MARGIN, arm.LIMITS[:arm.N_ACTIVE, 1] - MARGIN
    for row, i in enumerate(ids):
        rng = np.random.default_rng([int(seed), int(i), 1])
        if kind == "jittered":
            q[row] += rng.uniform(-cfg.eval.start_jitter_rad, cfg.eval.start_jitter_rad, arm.N_ACTIVE)
        else:
            q[row, SHOULDER] += rng.uniform(-cfg.eval.push_rad, cfg.eval.push_rad, 3)
    return np.clip(q, lo, hi)
