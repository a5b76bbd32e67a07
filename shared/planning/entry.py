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

With obstacles the entry candidates are the neurons the inhibited spreading reaches (so none is
inhibited), and the direct move itself is checked against the map: the nearest remembered
posture at each step of it must not be inhibited (``move_is_clear``); the nearest candidate whose
move passes is taken.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.images import GoalImage
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.wavefront import Wavefront

STEP_RAD = 0.02  # the direct move's check: one posture per this much of the largest joint change
TRIES = 16  # with obstacles: the nearest entry candidates whose direct move is checked, at most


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


def ranked(q_start: np.ndarray, q_of: np.ndarray, q_span: np.ndarray, max_rad: float,
           first: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The entry candidates within reach of a direct move, nearest first (the first is the entry
    neuron without obstacles): (positions into q_of (m,) int64, each move's largest joint change
    in rad (m,)); empty when none lies within max_rad.

    q_start: (5,) rad, the sensed joints. q_of: (n, 5) rad, the candidates' decoded joint
    positions. q_span: (5,) rad, the model's range of each joint: distances are measured in joints
    scaled by it (as the start image's tree is), so that a small joint's range counts as much as
    the shoulder's. max_rad: the largest entry move allowed, in rad of the largest joint change
    (inf: any). Equal distances keep the candidates' order (a stable sort's). first: only the
    first this many (None: all); the others are not sorted (a plan's reachable set runs to 10^5
    neurons, whose whole argsort took a third of an entry)."""
    if len(q_of) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    dq = np.asarray(q_of, np.float64) - np.asarray(q_start, np.float64)[None]
    d = np.einsum("ij,ij->i", dq / q_span, dq / q_span)
    move = np.abs(dq).max(axis=1)
    ok = np.flatnonzero(move <= max_rad)
    dd = d[ok]
    sel = np.arange(ok.size)
    if first is not None and first < ok.size:  # the nearest `first`, ties at the last one included
        sel = np.flatnonzero(dd <= np.partition(dd, first - 1)[first - 1])
    pos = ok[sel[np.argsort(dd[sel], kind="stable")][:first]]
    return pos.astype(np.int64), move[pos]


def move_is_clear(q_start: np.ndarray, q_end: np.ndarray, posture: Callable[[np.ndarray], np.ndarray],
                  blocked: np.ndarray, step_rad: float = STEP_RAD) -> bool:
    """Whether the straight joint move q_start -> q_end (5,) rad keeps clear of the inhibited
    neurons, as far as the map can tell: at every ``step_rad`` of the largest joint change
    (the end included, the start left out: the arm is there already), the neuron whose decoded
    joints are nearest (``posture``: (k, 5) rad -> (k,) neuron indices) must not be inhibited
    (``blocked`` (N,) bool). The map predicts the body at a posture by the nearest remembered
    posture; no forward kinematics. What it does not cover: the move is checked to the
    candidate's decoded joint positions, while the arm is commanded to its decoded commanded
    ones (a few mrad apart on a babbled neuron), and smoothing may leave the straight line."""
    q0, q1 = np.asarray(q_start, np.float64), np.asarray(q_end, np.float64)
    n = max(1, int(np.ceil(np.abs(q1 - q0).max() / step_rad)))
    t = np.arange(1, n + 1)[:, None] / n
    return not bool(blocked[posture(q0 + t * (q1 - q0))].any())


def path_is_clear(q: np.ndarray, posture: Callable[[np.ndarray], np.ndarray], blocked: np.ndarray,
                  step_rad: float = STEP_RAD) -> bool:
    """Whether every straight step of the joint path q (L, 5) rad keeps clear of the inhibited
    neurons as far as the map can tell: ``move_is_clear`` of each step q[i] -> q[i + 1], with one
    posture query for the whole path (the same postures, the same answer)."""
    q = np.asarray(q, np.float64)
    if len(q) < 2:
        return True
    d = np.diff(q, axis=0)
    n = np.maximum(1, np.ceil(np.abs(d).max(axis=1) / step_rad).astype(np.int64))  # points per step
    step = np.repeat(np.arange(len(d)), n)
    k = np.arange(step.size) - np.repeat(np.cumsum(n) - n, n) + 1  # 1 .. n within each step
    t = (k / n[step])[:, None]
    return not bool(blocked[posture(q[step] + t * d[step])].any())
