"""Obstacles in the map: inhibited neurons (the paper's closing section: "neurons that account for
the location of an obstacle could exert inhibitory activities").

A neuron is inhibited when the body it predicts lies inside an obstacle grown by the scene's
margin. What the map predicts of the body is what it learned, nothing else: with the paper's
layout the decoded hand of each connected neuron (``Model.hand``, chest frame, m), so the forearm
is invisible to the map and a plan around an obstacle may still sweep it through (the obstacle
experiment measures how often); with ``ae.vision = "arm"`` the decoded elbow and wrist too, and
the body is the chain shoulder - elbow - wrist - hand sampled every ``SPACING_M`` at most
(``body_points``). The shoulder is the one point not decoded: it does not move. No forward
kinematics and no collision checking against a model of the arm.

An inhibited neuron takes no part in a plan: spreading does not pass it (the wavefront never
activates it, so its beta stays 0), the competition never fires it (only active neurons are
candidates), and the goal and start images leave it out, so the walk goes around.
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import arm
from reach.shared.body.scene import Scene
from reach.shared.errors import BadRequest
from reach.shared.planning.images import GoalImage, StartImage


# Largest gap between two body points on a link (m): below the smallest grown obstacle
# (a 2 cm wall plus a 1 cm margin on either side), so no obstacle slips between two of them.
SPACING_M = 0.04
# The nominal link lengths (m: shoulder-elbow, elbow-wrist, wrist-hand; arm.ORIGINS, arm.HAND_OFFSET)
# set how many points each link gets; a neuron's own decoded points set where they lie.
_LINKS_M = (0.28, 0.278, 0.124)


def body_points(hand: np.ndarray, elbow_wrist: np.ndarray | None = None,
                spacing: float = SPACING_M) -> np.ndarray:
    """The predicted body per connected neuron, (Nc, K, 3) float32 m, chest frame.

    hand: (Nc, 3) decoded hands; elbow_wrist: (Nc, 6) decoded elbow and wrist (chest frame), or None
    (the paper's layout: K = 1, the hand alone). With them: points along shoulder -> elbow ->
    wrist -> hand, every ``spacing`` m at most on each link (K = the links' counts summed, plus the hand)."""
    hand = np.asarray(hand, np.float32)
    if elbow_wrist is None:
        return hand[:, None, :]
    ew = np.asarray(elbow_wrist, np.float32)
    shoulder = np.broadcast_to(np.asarray(arm.ORIGINS[0], np.float32), hand.shape)
    chain = (shoulder, ew[:, :3], ew[:, 3:], hand)
    out = []
    for (a, b), n in zip(zip(chain[:-1], chain[1:]), link_counts(spacing)):
        t = (np.arange(n, dtype=np.float32) / np.float32(n))[None, :, None]
        out.append(a[:, None, :] + t * (b - a)[:, None, :])
    out.append(hand[:, None, :])
    return np.concatenate(out, axis=1)


def link_counts(spacing: float = SPACING_M) -> np.ndarray:
    """(3,) int64: the points body_points puts on each link (shoulder-elbow, elbow-wrist, wrist-hand)."""
    return np.array([max(1, int(np.ceil(length / spacing))) for length in _LINKS_M], np.int64)


def distances(hand: np.ndarray, elbow_wrist: np.ndarray | None, scene: Scene, cap: float | np.ndarray,
              floor: float | None = None, spacing: float = SPACING_M) -> np.ndarray:
    """(Nc,) float64 m: per connected neuron the smallest signed distance of its predicted body
    (``body_points(hand, elbow_wrist)``: the hand alone without elbow_wrist) to an obstacle of
    ``scene`` when below ``cap`` m (a float, or (Nc,): each neuron's own), else inf; a value below
    ``floor`` (None: the smallest cap) may be any below it (the pass stops there). The neurons
    within grow m (margin + clearance) of an obstacle are ``distances(...) < grow`` for any grow
    in [floor, cap] (per neuron; shared/planning/body_kernels.py,
    compiled; no (Nc, K, 3) points). hand (Nc, 3), elbow_wrist (Nc, 6), chest frame, m."""
    from reach.shared.planning import body_kernels
    out = np.full(len(hand), np.inf)
    if not scene or len(hand) == 0:
        return out
    kinds, params, bounds = body_kernels.pack(scene)
    caps = body_kernels.caps_of(cap, len(hand))
    floor = float(caps.min()) if floor is None else float(floor)
    if elbow_wrist is None:
        # one thread: the hand's pass (5-10 ms on E8's map) split over two measured 0.96-1.15 of it
        body_kernels.points_distance(np.ascontiguousarray(hand, np.float32)[:, None, :], kinds, params, bounds,
                                     caps, floor, out)
        return out
    chain = np.concatenate([np.asarray(elbow_wrist, np.float32).reshape(-1, 2, 3),
                            np.asarray(hand, np.float32)[:, None, :]], axis=1)
    shoulder = np.asarray(arm.ORIGINS[0], np.float32).astype(np.float64)
    counts = link_counts(spacing)
    body_kernels.split_rows(len(hand), lambda lo, hi: body_kernels.chain_distance(
        chain[lo:hi], shoulder, counts, kinds, params, bounds, caps[lo:hi], floor, out[lo:hi]))
    return out


def mask_of(d: np.ndarray, connected: np.ndarray, n: int, grow: float | np.ndarray) -> np.ndarray:
    """(n,) bool: the neurons whose distance ``d`` (Nc,) m (``distances``) is below grow m (margin +
    clearance; a float, or (Nc,) per row: plan.error_ladder); connected (Nc,) the neuron of each
    row, n the map's neuron count."""
    mask = np.zeros(int(n), bool)
    mask[np.asarray(connected, np.int64)[d < grow]] = True
    return mask


def chain_mask(hand: np.ndarray, elbow_wrist: np.ndarray, connected: np.ndarray, n: int, scene: Scene,
               clearance: float = 0.0, spacing: float = SPACING_M) -> np.ndarray:
    """(n,) bool: the neurons whose predicted arm chain (``body_points(hand, elbow_wrist)``) has a
    point inside an obstacle of ``scene`` plus its margin and ``clearance`` m: the same mask as
    ``inhibited_mask(body_points(...))``, computed by a compiled kernel (``distances``). hand (Nc, 3),
    elbow_wrist (Nc, 6), chest frame, m."""
    if not scene:
        return np.zeros(int(n), bool)
    grow = float(scene.margin + float(clearance))
    return mask_of(distances(hand, elbow_wrist, scene, grow, spacing=spacing), connected, n, grow)


def inhibited_mask(body: np.ndarray, connected: np.ndarray, n: int, scene: Scene,
                   clearance: float = 0.0) -> np.ndarray:
    """(n,) bool: the neurons whose predicted body lies inside an obstacle of ``scene`` (plus its
    margin and ``clearance`` m, the body's extent around the predicted point), in numpy on any
    points: the reference the compiled ``distances`` is tested against.

    body: (Nc, 3) or (Nc, K, 3) m, chest frame: K predicted body points per connected neuron (the
    hand: K = 1); a neuron is inhibited when any of its points is inside. connected: (Nc,) int64,
    the neuron index of each row. n: the map's neuron count. Neurons with no row stay free (they
    have no synapse, so no plan reaches them anyway).
    """
    pts = np.asarray(body)
    if pts.ndim == 2:
        pts = pts[:, None, :]
    mask = np.zeros(int(n), bool)
    if not scene or len(pts) == 0:
        return mask
    grow = scene.margin + float(clearance)
    # Only the neurons whose body's bounding box meets an obstacle's (grown) box can be inside
    # one: the exact test runs on those (a few per cent of the map for a scene's obstacles).
    from reach.shared.planning import body_kernels
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    near = np.zeros(len(pts), bool)
    for b in body_kernels.pack(scene)[2]:  # each obstacle's (lo, hi)
        near |= np.all((hi >= b[:3] - grow) & (lo <= b[3:] + grow), axis=1)
    rows = np.flatnonzero(near)
    if rows.size:
        cand = pts[rows].astype(np.float64)
        inside = scene.inside(cand.reshape(-1, 3), grow).reshape(cand.shape[:2]).any(axis=1)
        mask[np.asarray(connected, np.int64)[rows[inside]]] = True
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
