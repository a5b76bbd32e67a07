"""Learned baselines: inverse models hand -> joints fitted on the babbled samples alone (the
sensorimotor models a developmental-robotics researcher would compare with, as in Explauto), no
oracle. Pure functions on numpy arrays; no I/O.

Both use only the babbled data the planner learned from, every time step of every trajectory
(not only trajectory ends): the hand positions (N, 3) m in the chest frame and the measured joint
positions (N, 5) rad that produced them (``babbled_samples``).

- *NN inverse model* (:func:`nn_goal`): the joints of the babbled sample whose hand is nearest
  the target.
- *LWLR inverse model* (:func:`lwlr_goal`): a locally weighted linear regression hand -> joints
  over the k babbled samples nearest the target, Gaussian weights of width ``bandwidth`` m,
  evaluated at the target. k and the bandwidth are chosen on a validation set
  (:func:`choose_lwlr`), never on the test goals.

Either joint goal is reached by a minimum-jerk move from the actual start (:func:`commands`),
executed in the sim like every other method.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from reach.shared.babbling import oracle
from reach.shared.body import arm, features, kinematics
from reach.shared.learning.dataset import Dataset

# The choice grid for LWLR (choose_lwlr): k nearest samples, Gaussian width in m.
LWLR_K = (8, 16, 32, 64, 128)
LWLR_BANDWIDTH = (0.005, 0.01, 0.02, 0.04)
RIDGE = 1e-6  # m^2 scale: keeps the local fit defined where the k hands are nearly collinear


@dataclass(frozen=True, kw_only=True, eq=False)
class Babbled:
    """The babbled samples an inverse model is fitted on: hand (N, 3) m chest frame, q (N, 5) rad
    (measured joint positions), and a k-d tree over hand."""

    hand: np.ndarray
    q: np.ndarray
    tree: cKDTree


def babbled_samples(train: Dataset) -> Babbled:
    """Every time step of the babbled dataset ``train`` as (hand, q) samples with their tree."""
    hand = np.asarray(train.hand, np.float64)
    q = np.asarray(train.samples[:, features.Q], np.float64)
    return Babbled(hand=hand, q=q, tree=cKDTree(hand))


def _clip(q: np.ndarray) -> np.ndarray:
    return np.clip(q, arm.LIMITS[:5, 0], arm.LIMITS[:5, 1])


def nn_goal(data: Babbled, target: np.ndarray) -> np.ndarray:
    """(5,) rad: the joints of the babbled sample whose hand is nearest the target (3,) m."""
    _, i = data.tree.query(np.asarray(target, np.float64).reshape(3))
    return data.q[int(i)].copy()


def lwlr_goal(data: Babbled, target: np.ndarray, k: int, bandwidth: float) -> np.ndarray:
    """(5,) rad: locally weighted linear regression q = b + A (h - target) over the k samples
    whose hand is nearest the target (3,) m, weights w_i = exp(-(d_i^2 - d_min^2) / (2 bandwidth^2))
    (the d_min shift only rescales all weights, and keeps them from underflowing far from the
    data), evaluated at the target (= b); clipped to the joint limits. k >= 1, bandwidth > 0 m.
    """
    if k < 1 or not bandwidth > 0:
        raise ValueError("lwlr_goal: need k >= 1 and bandwidth > 0")
    g = np.asarray(target, np.float64).reshape(3)
    d, idx = data.tree.query(g, k=min(int(k), len(data.hand)))
    d, idx = np.atleast_1d(d), np.atleast_1d(idx)
    w = np.exp(-(d**2 - d.min() ** 2) / (2.0 * bandwidth**2))
    X = np.hstack([np.ones((idx.size, 1)), data.hand[idx] - g])  # (k, 4): intercept, offsets in m
    sw = np.sqrt(w)[:, None]
    reg = RIDGE * np.diag([0.0, 1.0, 1.0, 1.0])  # ridge on the slope only, not the intercept
    beta = np.linalg.solve((X * sw).T @ (X * sw) + reg, (X * sw).T @ (data.q[idx] * sw))
    return _clip(beta[0])


def joint_goals(data: Babbled, target: np.ndarray, k: int, bandwidth: float) -> tuple[tuple[str, np.ndarray], ...]:
    """(("nn", q), ("lwlr", q)): both inverse models' joint goals (5,) rad for a target (3,) m;
    LWLR over the k nearest babbled samples with a Gaussian bandwidth (m)."""
    return ("nn", nn_goal(data, target)), ("lwlr", lwlr_goal(data, target, k, bandwidth))


def commands(q0: np.ndarray, q_goal: np.ndarray, cfg) -> np.ndarray:
    """(T, 10) [q, qd] commands every cfg.task.dt s: the minimum-jerk move from the actual start
    q0 (5,) rad to q_goal (5,) rad, as long as the velocity limits ask (at least
    cfg.task.min_duration_s), like the oracle's reach without its IK."""
    q0, q_goal = np.asarray(q0, np.float64), np.asarray(q_goal, np.float64)
    duration = oracle.duration_for(q0, q_goal, None, cfg)
    q, qd = oracle.min_jerk(q0, q_goal, duration, cfg.task.dt)
    return np.concatenate([q, qd], axis=1)


def lwlr_score(data: Babbled, targets: np.ndarray, k: int, bandwidth: float) -> float:
    """Median forward-kinematics error (m) of LWLR's joint goals on ``targets`` (n, 3) m:
    ||fk_hand(lwlr_goal(target)) - target||. The score the choice minimises (the sim tracks a
    resting command within a few mrad, so this is the distance up to that)."""
    q = np.stack([lwlr_goal(data, t, k, bandwidth) for t in np.asarray(targets, np.float64)])
    return float(np.median(np.linalg.norm(kinematics.fk_hand(q) - targets, axis=1)))


def choose_lwlr(data: Babbled, validation_targets: np.ndarray, ks: Sequence[int] = LWLR_K,
                bandwidths: Sequence[float] = LWLR_BANDWIDTH) -> dict:
    """The (k, bandwidth) of the grid with the lowest :func:`lwlr_score` on the validation targets
    (n, 3) m (ties: the first in grid order, smaller k first). Returns ``{"k", "bandwidth",
    "score_m", "grid": [[k, bandwidth, score_m], ...]}``."""
    grid = [[int(k), float(b), lwlr_score(data, validation_targets, k, b)] for k in ks for b in bandwidths]
    best = min(grid, key=lambda r: r[2])
    return dict(k=best[0], bandwidth=best[1], score_m=best[2], grid=grid)
