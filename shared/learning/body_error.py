"""How far the body is from where each neuron says it is: the map's own prediction error, learned
from the babbled samples (no forward kinematics).

A connected neuron predicts a body (its decoded hand; with ``ae.vision = "arm"`` also elbow and
wrist, chest frame). Each babbled sample fires its top-phi neurons (Alg. 1); the sample's seen
body is where the body was when those neurons fired. A neuron's **body error** is the largest
distance, over the samples that fired it and over the body's points, between the seen point and
the predicted one (m). It holds the decoder's error and the grid's (a neuron stands for a cell of
the latent space, not for one sample).

Why: planning around an obstacle inhibits the neurons whose predicted body lies within a
clearance of it (shared/planning/inhibition.py). Where the map is wrong by more than that
clearance, a plan passes neurons whose real body touches the obstacle: on E8's validation pairs
most collisions were grazes at a path neuron whose own decoded joints touch the obstacle though
its predicted body was clear (docs/benchmarks.md, section collision_causes;
docs/measurements/hand_clearance.md, section "The body error"). ``plan.error_ladder`` grows each
neuron's clearance by a multiple of its own body error (ReachPlanner.plan).
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import arm, features
from reach.shared.learning.model import connected_rows


def seen_points(A: np.ndarray, vision: str) -> np.ndarray:
    """(K, P, 3) float64 m, chest frame: the body the camera saw in motor-sensory states A (K, D):
    the hand (P = 1), or elbow, wrist and hand (P = 3) for vision "arm"."""
    A = np.asarray(A, np.float64)
    parts = (features.ELBOW, features.WRIST, features.VISION) if vision == "arm" else (features.VISION,)
    return np.stack([arm.head_to_chest(A[:, s]) for s in parts], axis=1)


def decoded_elbow_wrist(decoded: np.ndarray) -> np.ndarray:
    """(k, 2, 3) float64 m, chest frame: the elbow and the wrist of decoded states (k, D) of the arm
    layout (features.ELBOW, features.WRIST, seen from the head)."""
    d = np.asarray(decoded)
    # the columns first, then float64: the whole (k, 29) array cast first took 0.28 s on E8's arm map
    # (362,000 rows), every value the same either way
    return np.stack([arm.head_to_chest(np.asarray(d[:, features.ELBOW], np.float64)),
                     arm.head_to_chest(np.asarray(d[:, features.WRIST], np.float64))], axis=1)


def predicted_points(decoded: np.ndarray, hand: np.ndarray, vision: str) -> np.ndarray:
    """(Nc, P, 3) float64 m, chest frame: the body each connected neuron predicts (as seen_points):
    decoded (Nc, D) states, hand (Nc, 3) their hands in the chest frame (Model.hand)."""
    hand = np.asarray(hand, np.float64)
    if vision != "arm":
        return hand[:, None, :]
    return np.concatenate([decoded_elbow_wrist(decoded), hand[:, None, :]], axis=1)


def body_error(A: np.ndarray, fired: np.ndarray, connected: np.ndarray, predicted: np.ndarray,
               vision: str, prior: np.ndarray | None = None) -> np.ndarray:
    """(Nc,) float32 m: per connected neuron, the largest distance between a seen point of a sample
    that fired it and the point it predicts (0 for a neuron no sample fired).

    A (K, D) the samples' motor-sensory states; fired (K, phi) the neurons each fired (map indices,
    Alg. 1's top-phi); connected (Nc,) sorted neuron indices; predicted (Nc, P, 3)
    (predicted_points); prior (Nc,) an earlier error to keep the larger of (an online update adds
    samples to what the neurons have seen)."""
    connected = np.asarray(connected, np.int64)
    fired = np.asarray(fired, np.int64)
    if fired.ndim != 2 or len(fired) != len(A):
        raise ValueError(f"fired must be (K, phi) for K = {len(A)} samples, got {fired.shape}")
    seen = seen_points(A, vision)
    err = np.zeros(len(connected)) if prior is None else np.asarray(prior, np.float64).copy()
    if err.shape != (len(connected),):
        raise ValueError(f"prior must be ({len(connected)},), got {err.shape}")
    for j in range(fired.shape[1]):
        rows, ok = connected_rows(connected, fired[:, j])  # a neuron with no synapse has no row
        r = rows[ok]
        dist = np.linalg.norm(seen[ok] - predicted[r], axis=2).max(axis=1)
        np.maximum.at(err, r, dist)
    return err.astype(np.float32)
