"""Weighted mode: spreading that carries the synapse weights (issue 11: bundles whose weights matter).

In default mode every synapse passes activity in one wave, so a plan is a shortest path in hops
and the weights only break ties (lambda / (max_waves + 1) = 2.49 > max F = 1: chi = lambda beta + F
is decided by beta); lnr and fix bundles have the same topology and give the same plans. Here a
synapse of weight F passes activity after ``1 + kappa (1 - F / F_max)`` time units
(kappa = plan.facility): a strong, often practised link is an easy move, and activity crosses it
sooner (the paper's "facility"). A neuron's arrival time t_i is then its cheapest path to the goal
group under those delays, rounded to twelfths (weighted_kernels.spread: Dijkstra's search with a
bucket queue over the touched part of the map, stopped when the start's arrival is final), and
beta_i = 1 - t_i / T (T: the latest time kept).

The walk is Alg. 2's competition on that beta: from r, argmax over the successors n of
chi = lambda' beta_n + F[r, n] with lambda' = T F_max / kappa, which is argmin of
t_n + 1 + kappa (1 - F[r, n] / F_max): the successor through which r's activity arrived
(weighted_kernels.walk follows those arrivals, which also settles exact ties the way the
spreading did). With kappa = 0 this is default mode's shortest path in hops (ties aside).
Start and goal images, smoothing, the wider goal and the entry move are default mode's.
"""

from __future__ import annotations

import time

import numpy as np

from reach.shared.config import PlanConf
from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.modes.default import DefaultMode
from reach.shared.planning.result import PlanResult
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.sparse import I64
from reach.shared.planning.wavefront import check_goal, seed_order



def _kernels():
    from reach.shared.planning import weighted_kernels
    return weighted_kernels


def plan_weighted(g: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf,
                  scratch: Scratch | None = None, record: bool = False) -> PlanResult:
    """Weighted spreading from the goal group, then the walk along the arrivals (module doc).

    start: one neuron or a start group in order of preference: spreading stops when the first of
    its first conf.start_group neurons has its final arrival time; when the spreading dies out
    first, the most preferred of all of them that it reached. goal: the goal group with its seed
    waves (the time each goal neuron starts firing). conf: facility (kappa), max_waves (the latest
    arrival kept is max_waves (1 + kappa): default mode's hop budget along the weakest links, that
    times (1 + kappa) along the strongest), start_group.
    record: the arrivals in order, as one trace entry (time, neurons, beta).
    """
    t0 = time.perf_counter()
    if goal.seed_waves is None:
        raise ValueError("weighted mode needs the goal's seed waves")
    check_goal(g.n, goal.neurons, goal.seed_waves, goal.inhibited)
    starts = start.neurons
    if starts.size == 0 or (starts < 0).any() or (starts >= g.n).any():
        raise ValueError(f"start neuron(s) {starts.tolist()} out of range 0..{g.n - 1}")
    if scratch is None:
        scratch = Scratch(g.n)
    k = _kernels()
    kappa = float(conf.facility)
    T = k.TICKS
    limit = int(round(conf.max_waves * (1.0 + kappa) * T))
    if limit + k.ring_size(kappa) >= k.UNREACHED:  # arrival ticks are int32 (PlanConf's bounds keep far below)
        raise ValueError(f"weighted mode: max_waves {conf.max_waves} x (1 + facility {kappa}) is too long a time "
                         "for int32 ticks")
    # on the compact map (PlanGraph.numbering) when every goal neuron has a synapse, as the
    # wavefront: the same arrivals in the same order (each row keeps its synapses' order); a start
    # neuron off it has no synapse and is never reached
    num = g.numbering(goal.neurons)
    sc, P = num.scratch(scratch), num.P
    delay = g.delays(P, kappa)  # ticks per synapse, once per map and kappa
    blocked = num.mask(goal.inhibited)
    goal_idx, s_loc = num.local(goal.neurons), num.local(starts)
    primary = starts[:max(1, int(conf.start_group))]
    p_loc = s_loc[:primary.size]
    p_loc = p_loc[p_loc >= 0]
    dist, via, mark = sc.dist, sc.via, sc.fired  # fired: the start image's mark here
    order = seed_order(goal.seed_waves)
    seed_idx = goal_idx[order].astype(I64)
    seed_tick = goal.seed_waves[order].astype(I64) * T
    t1 = time.perf_counter()
    mark[p_loc] = True
    nt = 0

    def neuron(i: int) -> int:
        return int(i) if i < 0 else int(num.neurons(np.array([i]))[0])

    def arrival(i: np.ndarray) -> np.ndarray:  # arrival ticks of start neurons i (their local index), inf: none
        d = np.where(i >= 0, dist[np.maximum(i, 0)], k.UNREACHED).astype(np.float64)
        return np.where(d == k.UNREACHED, np.inf, d)

    try:
        code, hit, nt = k.spread(P.indptr, P.indices, delay, dist, via, sc.queue, seed_idx, seed_tick,
                                 blocked, mark, limit, k.ring_size(kappa), k.AHEAD)
        status = k.STATUS[code]
        r0 = neuron(hit)
        if status != "reached":
            reached = np.flatnonzero(np.isfinite(arrival(s_loc)))
            if reached.size:
                status, r0 = "reached", int(starts[reached[0]])
        r0 = int(starts[0]) if r0 < 0 else r0
        r_loc = int(num.local(np.array([r0]))[0])
        t2 = time.perf_counter()
        if status == "reached":
            buf = np.empty(nt + 1, I64)
            n = k.walk(via, r_loc, buf)
            path, reason = num.neurons(buf[:n]), "goal"
        else:
            path, reason = np.array([r0], I64), status
        trace = []
        if record and nt:
            idx = sc.queue[:nt].astype(I64)
            trace = [(0, num.neurons(idx), 1.0 - dist[idx].astype(np.float64) / limit)]
        t_r0 = float(arrival(np.array([r_loc]))[0])
        t_start = t_r0 / T if np.isfinite(t_r0) else -1.0
    except BaseException:  # spread may have written dist / via before it failed: clean all of it
        dist.fill(k.UNREACHED)
        via.fill(-1)
        raise
    finally:
        mark[p_loc] = False
        k.clear(dist, via, sc.queue, nt)
    t3 = time.perf_counter()
    waves = int(np.ceil(t_start)) + 1 if t_start >= 0 else 0
    moved = len(path) > 1
    return PlanResult(reached=reason == "goal", neurons=path, steps=len(path) - 1,
                      first_move_step=0 if moved else -1, first_move_update=waves if moved else -1,
                      reason=reason, mode="weighted", waves=waves, touched=int(nt), beta_trace=trace,
                      timing=dict(setup=t1 - t0, spread=t2 - t1, walk=t3 - t2, total=t3 - t0))


class WeightedMode(DefaultMode):
    """Default mode with weighted spreading: the same images, smoothing, wider goal and entry."""

    name = "weighted"

    def plan(self, graph: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf,
             scratch: Scratch | None = None, record: bool = False) -> PlanResult:
        return plan_weighted(graph, start, goal, conf, scratch, record)
