"""Goals for planning (paper III-B "image of completion", V-D).

Two kinds, both on the CONNECTED neurons of a model only (a neuron without synapses can be
neither reached nor left; a prototype of the paper's algorithm saw 12.5 % of test goals' nearest neuron unreachable):

- ``state_goal``: the paper's goal, one neuron: the connected neuron nearest a motor-sensory
  state x in the map's coordinates (W rows are unit vectors, so nearest = most active, W_i . x).
- ``target_goal``: an image of completion over the visual subspace alone: every connected neuron
  whose decoded hand position lies within ``radius`` of a Cartesian target (chest frame, m). For
  the default planner each gets a seed wave round(seed_waves * d / radius) (nearer the target
  fires earlier: a graded image); ``target_gamma`` gives the faithful planner's graded goal
  activity gamma_i = 1 - d_i / radius instead.

Trees are built once per model (``build_trees``) and passed in.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from reach.shared import errors
from reach.shared.learning.model import Model
from reach.shared.planning.hand_grid import HandGrid
from reach.shared.planning.sparse import is_sorted


class Unreachable(errors.Unreachable):
    """No connected neuron's hand lies within the goal radius of the target."""

    def __init__(self, target: np.ndarray, radius: float, distance: float) -> None:
        self.target = np.asarray(target, np.float64)
        self.radius = float(radius)
        self.distance = float(distance)  # m, from the target to the nearest connected neuron's hand
        super().__init__(f"target {np.round(self.target, 4).tolist()} is {self.distance * 100:.2f} cm from the "
                         f"nearest learned hand position (goal radius {self.radius * 100:.2f} cm)")


def build_trees(model: Model) -> tuple[cKDTree, cKDTree]:
    """(tree over W[connected] (Nc, d + 1), tree over hand (Nc, 3)); row k is model.connected[k]."""
    return cKDTree(np.asarray(model.W[model.connected], np.float64)), cKDTree(np.asarray(model.hand, np.float64))


def state_goal(model: Model, x: np.ndarray, tree_connected: cKDTree) -> int:
    """The connected neuron nearest x ((d + 1,) unit-norm map coordinates, pseudo-feature first).

    On the unit sphere the Euclidean nearest centre is the most active RBF (largest W_i . x).
    """
    x = np.asarray(x, np.float64).ravel()
    if x.size != model.W.shape[1]:
        raise ValueError(f"state has {x.size} coordinates, the map {model.W.shape[1]}")
    _, k = tree_connected.query(x)
    return int(model.connected[int(k)])


def nearest_hand_neuron(model: Model, target: np.ndarray, tree_hand: cKDTree) -> int:
    """The paper's goal neuron for a Cartesian target (3,) m: the connected neuron whose decoded
    hand position is nearest the target (faithful mode)."""
    target = np.asarray(target, np.float64).ravel()
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ValueError(f"target must be 3 finite coordinates, got {target}")
    _, k = tree_hand.query(target)
    return int(model.connected[int(k)])


def _group(model: Model, target: np.ndarray, radius: float, tree_hand: cKDTree) -> tuple[np.ndarray, np.ndarray]:
    """(idx (k,) int64 sorted neuron indices, d (k,) float64 m) of the connected neurons whose hand
    lies within radius of target (3,); raises Unreachable when there is none."""
    target = np.asarray(target, np.float64).ravel()
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ValueError(f"target must be 3 finite coordinates, got {target}")
    if radius <= 0:
        raise ValueError("goal radius must be > 0")
    if isinstance(tree_hand, HandGrid):  # compiled: rows ascending (so are their neurons), distances
        rows, d = tree_hand.ball(target, radius)
    else:
        rows = np.asarray(tree_hand.query_ball_point(target, radius), np.int64)
        # index first: casting the whole hand array to float64 cost ~1 ms per goal on a 360k-neuron map
        d = np.linalg.norm(np.asarray(model.hand[rows], np.float64) - target, axis=1)
    if rows.size == 0:
        dn, _ = tree_hand.query(target)
        raise Unreachable(target, radius, float(dn))
    idx = np.asarray(model.connected, np.int64)[rows]
    if not is_sorted(idx):  # the k-d tree's list is in no order (rows, so neurons, are unique)
        order = np.argsort(idx)
        idx, d = idx[order], d[order]
    return idx, d


def target_goal(model: Model, target: np.ndarray, radius: float, seed_waves: int,
                tree_hand: cKDTree) -> tuple[np.ndarray, np.ndarray]:
    """Default planner's goal group for a Cartesian target (3,) m: (idx (k,) int64, seeds (k,) int64).

    seeds_i = round(seed_waves * d_i / radius) in 0..seed_waves: the wave at which goal neuron i
    starts firing (latency code: the neurons nearest the target fire first).
    """
    idx, d = _group(model, target, radius, tree_hand)
    seeds = np.rint(seed_waves * np.minimum(d / radius, 1.0)).astype(np.int64)
    return idx, seeds


def target_gamma(model: Model, target: np.ndarray, radius: float,
                 tree_hand: cKDTree) -> tuple[np.ndarray, np.ndarray]:
    """Faithful planner's goal activity for a target: (idx (k,) int64, gamma (k,) = 1 - d / radius)."""
    idx, d = _group(model, target, radius, tree_hand)
    return idx, np.clip(1.0 - d / radius, 0.0, 1.0)
