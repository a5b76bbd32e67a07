"""The replay baseline: the babbled trajectory whose end is closest to the target, replayed from
the test start (the nearest-neighbour answer the learned planners are compared with). Pure.
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import features
from reach.shared.learning.dataset import Dataset
from reach.shared.planning.time_law import time_law


def choice(train: Dataset, q_starts_train: np.ndarray, q0: np.ndarray, target: np.ndarray) -> int:
    """Index of the babbled episode to replay: from the babbled start nearest q0 (joint space),
    the one whose final hand is closest to the target.

    q_starts_train: (S, 5) rad, the babbled start poses (``train.start_id`` indexes them);
    q0: (5,) rad, the test start; target: (3,) m, chest frame.
    """
    s = int(np.argmin(np.linalg.norm(q_starts_train - q0, axis=1)))
    cand = np.flatnonzero(train.start_id == s)
    ends = train.hand[train.offsets[cand + 1] - 1]
    return int(cand[np.argmin(np.linalg.norm(ends - target, axis=1))])


def commands(train: Dataset, j: int, q0: np.ndarray, dt: float, min_duration_s: float) -> np.ndarray:
    """(T, 10) [q, qd] commands every ``dt`` s that play episode j's commanded joint path, preceded
    by the test start q0 (5,) rad, with the planner's time law (at least ``min_duration_s`` s)."""
    q_path = np.vstack([q0[None], train.episode(j)[:, features.CMD_Q]])
    _, cmd = time_law(q_path, dt, min_duration_s)
    return cmd
