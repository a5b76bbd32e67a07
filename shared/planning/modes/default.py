"""Default mode: what works on the learned maps, spreading as a latency-coded wavefront.

Spreading activation runs as a wavefront from the goal group backwards through B
(shared/planning/wavefront.py): a neuron's activation encodes its arrival order, so beta keeps
a gradient everywhere instead of saturating, and spreading stops as soon as the wavefront
reaches the start (property 1: no motion before that); the walk is Alg. 2's competition
chi = lambda beta + F[r, n] on that beta, and it ends at a goal neuron that has no successor of
higher beta (a local source of the goal group). The measurements that chose it over Alg. 2 as
written are in docs/measurements/planning.md.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse as sp

from reach.shared.body import features
from reach.shared.config import PlanConf
from reach.shared.planning import entry, goals
from reach.shared.planning.graph import PlanGraph, as_graph
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.modes.base import Mode
from reach.shared.planning.result import PlanResult, Reason
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.sparse import I64, is_sorted
from reach.shared.planning.wavefront import Wavefront, compiled_kernels


_NO_IDS = np.zeros(0, np.int64)


def _walk(g: PlanGraph, start: int, wf: Wavefront, goals_sorted: np.ndarray, lam: float,
          max_steps: int) -> tuple[np.ndarray, Reason]:
    """Alg. 2's competition from start on the wavefront's latency code, until a local source
    (compiled: kernels.walk).

    Per step: chi_n = lambda beta_n + F[r, n] over the active successors n of r, written on the
    waves (beta_n = 1 - wave_n q, q = 1 / (max_waves + 1)) as F[r, n] - lambda q wave_n + lambda,
    argmax. Refractoriness cannot bind on a static latency code (beta rises strictly along the
    walk, so no neuron comes twice); should the winner have fired already, that step is run by the
    general competition (competition.choose's rule) with the refractory set. Stops at a goal neuron
    with no successor of higher beta ("goal"), at a neuron with no candidate ("stuck"), or after
    max_steps moves ("max_step"). goals_sorted: the goal neurons, sorted. Returns (path (L,) int64,
    reason).
    """
    k = compiled_kernels()
    # on the wavefront's map (the compact one: each row keeps its synapses' order, so the
    # successors come in the same order and ties break the same way); the kernel looks goal
    # neurons up by bisection among the map's neurons (ids: each position's neuron)
    B = wf.num.B
    buf = np.empty(max_steps + 2, I64)
    ids = wf.num.ids if wf.num.ids is not None else _NO_IDS
    n, code = k.walk(B.indptr, B.indices, B.data, wf.wave, wf.scratch.fired, goals_sorted, ids,
                     int(wf.local(start)[0]), float(lam), wf.max_waves + 1.0, int(max_steps), buf)
    return wf.num.neurons(buf[:n]), k.REASON[code]


def plan_default(B: PlanGraph | sp.spmatrix, start: StartImage, goal: GoalImage, conf: PlanConf,
                 scratch: Scratch | None = None, record: bool = False) -> PlanResult:
    """Default planner: latency-coded wavefront spreading, then Alg. 2's competition.

    B: (N, N) CSR post x pre, or a PlanGraph. start: one neuron, or a start GROUP (k,) of
    candidate neurons in order of preference (nearest the sensed state first): spreading stops
    at the first wave that reaches any of the first conf.start_group of them, and the most
    preferred active one is the start (the paper's discussion: states as groups of neurons; the
    single nearest neuron is often a babbled trajectory's END, a sink with no way out; see
    docs/measurements/planning.md); when the wavefront dies out first, the most preferred of all
    k that it reached. goal: the goal group and the wave at which each of its neurons starts
    firing, seed_waves (k,) int (0 for a single goal neuron; goals.target_goal grades it by
    distance to the target). conf: lam, max_waves, max_step, start_group. scratch: a Scratch of
    N neurons (None: a new one).

    Spreading (replaces eq. 3): wave w activates the not-yet-active predecessors of wave w - 1
    (sparse row gathers on B.T, no loop over neurons) and the goal neurons seeded at w;
    beta_i = 1 - wave_i / (max_waves + 1). It stops as soon as the start is active (property 1:
    movement begins only then), or with "no_path" when the wavefront dies out, or "max_waves".

    Walk: from r, candidates are the successors with beta > 0 that are not refractory,
    chi = lambda beta + F[r, n], the argmax fires. Every non-goal active neuron has a successor
    one wave earlier (the one that activated it), so beta rises by 1 / (max_waves + 1) per move,
    and with lambda / (max_waves + 1) > max F (1e3 / 401 = 2.5 > 1 with the paper's lambda) the
    gradient decides and F only breaks ties between equally near successors (it prefers the
    bundle's centre): the walk takes exactly wave(start) - wave(end) moves, never revisits a neuron
    and never gets stuck. The step cap is max(conf.max_step, wave(start) + 1), so the paper's 80
    steps never cut a path short (the path length is known from the wave count). The path is
    thus a shortest one in synapse hops (property 2). It ends at a goal neuron with no successor
    of higher beta: where the graded image of completion is nearest its centre along the bundles
    (a goal neuron whose seed wave is earlier than the wave from the centre would reach it counts
    as arrival).

    Why not eq. 3: each change answers one of faithful mode's measured failures (divergence and
    saturation, the late first move, the walker passing its goal); the figures and where they
    came from are in docs/measurements/planning.md (section default mode).
    """
    t0 = time.perf_counter()
    g = as_graph(B)
    if goal.seed_waves is None:
        raise ValueError("default mode needs the goal's seed waves")
    idx, seeds = goal.neurons, goal.seed_waves
    # the walk's goal test: a binary search (np.unique took 0.5 ms); a target's image comes sorted
    # (np.sort of a sorted 10,000 took 0.33 ms)
    goals_sorted = idx if is_sorted(idx) else np.sort(idx)
    starts = start.neurons
    if starts.size == 0 or (starts < 0).any() or (starts >= g.n).any():
        raise ValueError(f"start neuron(s) {starts.tolist()} out of range 0..{g.n - 1}")
    if scratch is None:
        scratch = Scratch(g.n)
    # obstacles: inhibited neurons never join the wavefront, so the walk (active neurons only)
    # never fires them
    wf = Wavefront(g, idx, seeds, conf.max_waves, scratch, record=record, blocked=goal.inhibited)
    t1 = time.perf_counter()
    try:
        if starts.size == 1:
            r0 = int(starts[0])
            status = wf.run_until(r0)
        else:
            primary = starts[:max(1, int(conf.start_group))]
            status, r0 = wf.run_until_any(primary)
            if status == "no_path" and starts.size > primary.size:
                # the wavefront is complete: take the most preferred candidate it reached
                act = np.flatnonzero(wf.wave_of(starts) >= 0)
                if act.size:
                    status, r0 = "reached", int(starts[act[0]])
            r0 = int(starts[0]) if r0 < 0 else r0
        t2 = time.perf_counter()
        if status != "reached":
            path, reason = [r0], status
        else:
            cap = max(int(conf.max_step), wf.wave_of(r0) + 1)  # binds only if F can outvote beta
            path, reason = _walk(g, r0, wf, goals_sorted, conf.lam, cap)
        waves, touched, trace = wf.w + 1, wf.n_touched, wf.trace
        # died out or out of waves: what it reached is every neuron with a path into the goal group
        # within max_waves, the entry move's candidates (entry.reachable's set, without its spreading)
        reachable = wf.active if status in ("no_path", "max_waves") and conf.entry == "nearest" else None
    finally:
        wf.reset()
    t3 = time.perf_counter()
    reached = reason == "goal"
    return PlanResult(reached=reached, neurons=np.asarray(path, I64), steps=len(path) - 1,
                      first_move_step=0 if len(path) > 1 else -1,
                      first_move_update=waves if len(path) > 1 else -1,
                      reason=reason, mode="default", waves=waves, touched=touched, beta_trace=trace,
                      timing=dict(setup=t1 - t0, spread=t2 - t1, walk=t3 - t2, total=t3 - t0), reachable=reachable)


class DefaultMode(Mode):
    """The wavefront planner: a start image over the proprioceptive positions (the nearest
    movers), a goal group seeded by distance to the target, the decoded path smoothed before
    execution, and one wider goal image when the first has no path."""

    name = "default"
    smooths = True
    inhibits = True  # plans around obstacles (GoalImage.inhibited)

    def plan(self, graph: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf,
             scratch: Scratch | None = None, record: bool = False) -> PlanResult:
        return plan_default(graph, start, goal, conf, scratch, record)

    def start_image(self, planner, conf, joints, state) -> StartImage:
        group = planner.start_group(joints, state, conf.start_group * conf.start_fallback)  # checks joints / state
        q = np.asarray(joints if joints is not None else np.asarray(state)[features.Q], np.float64)
        return StartImage.of(group, q)

    def goal_image(self, planner, target, radius, conf) -> GoalImage:
        idx, seeds = goals.target_goal(planner.model, target, radius, conf.goal_seed_waves, planner.tree_hand)
        return GoalImage(neurons=idx, seed_waves=seeds, target=target, radius=radius)

    def goal_at(self, neuron: int) -> GoalImage:
        return GoalImage.seeded([neuron])

    def replan(self, planner, result, start, goal, conf, scratch, record):
        """No path from a target's image of completion: widen it to everything within
        reach_tolerance, graded at the same waves per metre (held-out off-arc goals often have
        no path from the narrow group, see docs/measurements/planning.md). Still none (a start
        that no bundle leaves) and plan.entry = "nearest": enter the map (``enter``; with obstacles
        by a direct move the map sees clear of them)."""
        if result.reason == "no_path" and goal.target is not None and conf.goal_radius < conf.reach_tolerance:
            wide = dataclasses.replace(conf, goal_radius=conf.reach_tolerance, goal_seed_waves=int(round(
                conf.goal_seed_waves * conf.reach_tolerance / conf.goal_radius)))
            goal = dataclasses.replace(planner.goal_of_target(goal.target, wide, inhibited=goal.inhibited),
                                       entry_inhibited=goal.entry_inhibited)
            result = self.plan(planner.graph, start, goal, wide, scratch, record)
            conf = wide
        if result.reason in ("no_path", "max_waves") and conf.entry == "nearest" and start.q is not None:
            result = self.enter(planner, result, start, goal, conf, scratch, record)
        return result, goal

    def enter(self, planner, result: PlanResult, start: StartImage, goal: GoalImage, conf: PlanConf,
              scratch: Scratch, record: bool) -> PlanResult:
        """The plan from the entry neuron (shared/planning/entry.py): the reachable neuron whose
        decoded joints are nearest the sensed ones; the planner's start prefix (the sensed joints
        before the first neuron) is the direct move there. ``result`` when none lies within
        plan.entry_max_rad. With obstacles (goal.inhibited) the candidates are the ones the
        inhibited spreading reaches, and the nearest of the first entry.TRIES whose direct move
        passes entry.move_is_clear on the map (against goal.entry_inhibited when set) is taken."""
        # the failed plan's reached set when it kept it (default mode), else spread for it (weighted);
        # sorted: their rows are then looked up and gathered in order (unsorted, the look-up took
        # longer than the sort), and ties in joint distance go to the lower neuron index
        cand = (np.sort(result.reachable) if result.reachable is not None
                else entry.reachable(planner.graph, goal, conf.max_waves, scratch))
        q_of = planner.model.decoded[planner.row(cand), features.Q]
        order, moves = entry.ranked(start.q, q_of, planner.q_span, conf.entry_max_rad,
                                    first=entry.TRIES if goal.inhibited is not None else 1)
        if goal.inhibited is not None:
            blocked = goal.inhibited if goal.entry_inhibited is None else goal.entry_inhibited
            k = next((k for k, j in enumerate(order[:entry.TRIES])
                      if entry.move_is_clear(start.q, q_of[j], planner.posture_neurons, blocked)), -1)
            order, moves = (order[k:k + 1], moves[k:k + 1]) if k >= 0 else (order[:0], moves[:0])
        if order.size == 0:
            return result
        n, move = int(cand[order[0]]), float(moves[0])
        res = self.plan(planner.graph, StartImage.of(n, start.q), goal, conf, scratch, record)
        return dataclasses.replace(res, entry_rad=move) if res.reached else result
