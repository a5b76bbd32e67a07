"""Entering the map from a pose no bundle leaves (issue 11: start anywhere).

Bundles learned from babbling that always began at a few fixed poses have no way out of any
other pose: from a start midway between two babbled starts the spreading from the goal may die
out before it reaches any neuron near the start (measured: the "no_path" plans of E6's held-out
starts). A reacher that knows where it is and where the practised movements run can first move
to the nearest remembered posture from which a practised movement leads to the goal, then follow
it. This module picks that posture from the map alone: among the neurons the goal's spreading
activates (every one of them has a path to the goal along synapses), the one whose decoded joint
positions are nearest the sensed ones. No oracle, no forward kinematics: the distance is in the
map's own prediction of the joints.
"""

from __future__ import annotations

import numpy as np

from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.images import GoalImage
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.wavefront import Wavefront


def reachable(g: PlanGraph, goal: GoalImage, max_waves: int, scratch: Scratch) -> np.ndarray:
    """The neurons (m,) int64, sorted, from which a path along synapses leads into the goal
    group within ``max_waves`` hops (the goal's spreading run to exhaustion; inhibited neurons,
    ``goal.inhibited``, are left out as the spreading leaves them out)."""
    seeds = np.zeros(goal.neurons.size, np.int64) if goal.seed_waves is None else goal.seed_waves
    wf = Wavefront(g, goal.neurons, seeds, max_waves, scratch, blocked=goal.inhibited)
    try:
        return wf.run_all(max_waves)
    finally:
        wf.reset()


def nearest_entry(q_start: np.ndarray, candidates: np.ndarray, q_of: np.ndarray,
                  q_span: np.ndarray, max_rad: float) -> tuple[int, float]:
    """The entry neuron: the candidate whose decoded joint positions are nearest q_start.

    q_start: (5,) rad, the sensed joints. candidates: (m,) int64 neuron indices. q_of: (m, 5)
    rad, their decoded joint positions (the same order). q_span: (5,) rad, the model's range of
    each joint: distances are measured in joints scaled by it (as the start image's tree is), so
    that a small joint's range counts as much as the shoulder's. max_rad: the largest entry move
    allowed, in rad of the largest joint change (inf: any).
    Returns (neuron, the entry move's largest joint change in rad), or (-1, inf) when no
    candidate lies within max_rad.
    """
    if candidates.size == 0:
        return -1, float("inf")
    dq = np.asarray(q_of, np.float64) - np.asarray(q_start, np.float64)[None]
    d = np.einsum("ij,ij->i", dq / q_span, dq / q_span)
    order = np.argsort(d, kind="stable")
    move = np.abs(dq[order]).max(axis=1)
    ok = np.flatnonzero(move <= max_rad)
    if ok.size == 0:
        return -1, float("inf")
    j = order[ok[0]]
    return int(candidates[j]), float(move[ok[0]])
