"""Obstacles in the map: inhibited neurons (the paper's closing section: "neurons that account for
the location of an obstacle could exert inhibitory activities").

A neuron is inhibited when the body it predicts lies inside an obstacle grown by the scene's
margin. What the map predicts of the body is what it learned, nothing else: today the decoded
hand of each connected neuron (``Model.hand``, chest frame, m). No forward kinematics and no
collision checking: the forearm is invisible to the map, so a plan around an obstacle may still
sweep the forearm through it (the obstacle experiment measures how often).

An inhibited neuron takes no part in a plan: spreading does not pass it (the wavefront never
activates it, so its beta stays 0), the competition never fires it (only active neurons are
candidates), and the goal and start images leave it out, so the walk goes around.
"""

from __future__ import annotations

import numpy as np

from reach.shared.body.scene import Scene
from reach.shared.errors import BadRequest
from reach.shared.planning.images import GoalImage, StartImage


def inhibited_mask(body: np.ndarray, connected: np.ndarray, n: int, scene: Scene,
                   clearance: float = 0.0) -> np.ndarray:
    """(n,) bool: the neurons whose predicted body lies inside an obstacle of ``scene`` (plus its
    margin and ``clearance`` m, the body's extent around the predicted point).

    body: (Nc, 3) or (Nc, K, 3) m, chest frame: K predicted body points per connected neuron (the
    hand: K = 1); a neuron is inhibited when any of its points is inside. connected: (Nc,) int64,
    the neuron index of each row. n: the map's neuron count. Neurons with no row stay free (they
    have no synapse, so no plan reaches them anyway).
    """
    pts = np.asarray(body, np.float64)
    if pts.ndim == 2:
        pts = pts[:, None, :]
    mask = np.zeros(int(n), bool)
    if not scene or len(pts) == 0:
        return mask
    inside = scene.inside(pts.reshape(-1, 3), scene.margin + float(clearance)).reshape(pts.shape[:2]).any(axis=1)
    mask[np.asarray(connected, np.int64)[inside]] = True
    return mask


def start_image(start: StartImage, inhibited: np.ndarray) -> StartImage:
    """The start image without its inhibited neurons (order kept); BadRequest (field obstacles)
    when every one of them is inhibited: the start itself lies inside an obstacle for the map."""
    keep = start.neurons[~inhibited[start.neurons]]
    if keep.size == 0:
        raise BadRequest("obstacles: every neuron of the start image predicts the hand inside an obstacle "
                         "(grown by the margin): the map puts the start inside it", field="obstacles")
    return StartImage.of(keep, start.q)


def goal_image(goal: GoalImage, inhibited: np.ndarray) -> GoalImage:
    """The goal image without its inhibited neurons, carrying the mask for the mode's spreading
    (``GoalImage.inhibited``); BadRequest (field obstacles) when no goal neuron is left."""
    keep = ~inhibited[goal.neurons]
    if not keep.any():
        raise BadRequest("obstacles: every learned hand position near the target is inside an obstacle "
                         "(grown by the margin)", field="obstacles")
    return GoalImage(neurons=goal.neurons[keep],
                     seed_waves=None if goal.seed_waves is None else goal.seed_waves[keep],
                     gamma=None if goal.gamma is None else goal.gamma[keep],
                     target=goal.target, radius=goal.radius, inhibited=inhibited)


def refuse_target(scene: Scene, target: np.ndarray) -> None:
    """BadRequest naming ``obstacles`` when target (3,) m lies inside an obstacle (plus the margin)."""
    hit = scene.which(np.asarray(target, np.float64))
    if hit is not None:
        raise BadRequest(f"obstacles[{hit}]: the target {np.round(np.asarray(target), 4).tolist()} is inside it "
                         f"(grown by the {scene.margin} m margin)", field="obstacles")
