"""Weighted mode (shared/planning/modes/weighted.py): a synapse's weight sets how soon activity
passes it, so strong bundles win over weak ones where default mode's hop count cannot tell them
apart, and a longer path of strong links can beat a shorter one of weak links."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from reach.shared.config import PlanConf
from reach.shared.planning import GoalImage, StartImage, plan_default, plan_weighted
from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.scratch import Scratch

CONF = PlanConf(mode="weighted", facility=1.0, start_group=1)


def graph(n: int, edges: list[tuple[int, int, float]]) -> PlanGraph:
    """B (post x pre as the model stores it: B[r, n] > 0, n fires after r) from (r, n, F)."""
    r, c, w = zip(*edges)
    return PlanGraph(sp.csr_matrix((np.array(w, np.float32), (r, c)), shape=(n, n)))


def test_the_strong_bundle_wins_where_hops_tie():
    # s=0 -> a=1 (1.0) -> b=2 (0.34) -> g=5 (1.0); s -> c=3 (0.9) -> d=4 (0.9) -> g (1.0)
    g = graph(6, [(0, 1, 1.0), (1, 2, 0.34), (2, 5, 1.0), (0, 3, 0.9), (3, 4, 0.9), (4, 5, 1.0)])
    start, goal = StartImage.of(0), GoalImage.seeded([5])
    w = plan_weighted(g, start, goal, CONF)
    d = plan_default(g, start, goal, dataclasses.replace(CONF, mode="default"))
    assert w.reached and w.neurons.tolist() == [0, 3, 4, 5]  # 3.2 time units against 3.66
    assert d.reached and d.neurons.tolist() == [0, 1, 2, 5]  # greedy on F at the first step


def test_a_longer_path_of_strong_links_beats_a_short_weak_one():
    # s=0 -> x=1 (0.1) -> g=4; s -> y=2 -> z=3 -> g, all 1.0
    g = graph(5, [(0, 1, 0.1), (1, 4, 0.1), (0, 2, 1.0), (2, 3, 1.0), (3, 4, 1.0)])
    start, goal = StartImage.of(0), GoalImage.seeded([4])
    assert plan_weighted(g, start, goal, CONF).neurons.tolist() == [0, 2, 3, 4]  # 3 against 3.8
    assert plan_weighted(g, start, goal, dataclasses.replace(CONF, facility=0.0)).neurons.tolist() == [0, 1, 4]
    assert plan_default(g, start, goal, CONF).neurons.tolist() == [0, 1, 4]


def test_seed_times_grade_the_goal_group():
    # two goal neurons one hop from the start; the one seeded later loses
    g = graph(3, [(0, 1, 1.0), (0, 2, 1.0)])
    res = plan_weighted(g, StartImage.of(0), GoalImage.seeded([1, 2], np.array([3, 0])), CONF)
    assert res.neurons.tolist() == [0, 2]


@pytest.mark.parametrize("seed", range(20))
def test_random_maps_reach_when_a_path_exists_and_leave_the_scratch_clean(seed):
    rng = np.random.default_rng(seed)
    n = 60
    m = sp.random(n, n, density=0.06, random_state=rng, format="csr", dtype=np.float32)
    m.data = 0.3 + 0.7 * m.data
    g = PlanGraph(m)
    s = Scratch(n)
    blocked = rng.random(n) < 0.1
    blocked[[0, n - 1]] = False
    goal = GoalImage(neurons=[n - 1], seed_waves=[0], inhibited=blocked)
    w = plan_weighted(g, StartImage.of(0), goal, CONF, s)
    d = plan_default(g, StartImage.of(0), goal, dataclasses.replace(CONF, mode="default"), s)
    assert s.clean
    assert w.reached == d.reached  # the same reachability: only the route differs
    if w.reached:
        path = w.neurons
        assert path[0] == 0 and path[-1] == n - 1 and not blocked[path].any()
        assert all(g.B[a, b] > 0 for a, b in zip(path[:-1], path[1:]))
        assert len(set(path.tolist())) == len(path)
        # its time is the least over paths: never more than the default route's (in the kernel's
        # ticks, twelfths of a wave, as it rounds each delay)
        def cost(p):
            return sum(round(12 * (1 + (1 - g.B[a, b] / g.max_weight))) for a, b in zip(p[:-1], p[1:]))
        assert cost(path) <= cost(d.neurons)
    else:
        assert w.reason in ("no_path", "max_waves") and w.neurons.tolist() == [0]


def test_a_goal_neuron_seeded_long_after_the_others_is_still_reached():
    # goal 3 starts firing at wave 100 (far beyond the ring of buckets); nothing else is in flight
    # between: the search jumps to it. Start 0 leads only to 3.
    g = graph(5, [(0, 3, 1.0), (1, 4, 1.0)])
    res = plan_weighted(g, StartImage.of(0), GoalImage.seeded([4, 3], np.array([0, 100])), CONF)
    assert res.reached and res.neurons.tolist() == [0, 3] and res.waves == 102


def test_the_start_group_falls_back_to_the_most_preferred_reached():
    g = graph(4, [(1, 3, 1.0), (2, 3, 1.0)])  # 0 has no way to the goal 3
    conf = dataclasses.replace(CONF, start_group=1)
    res = plan_weighted(g, StartImage.of([0, 2, 1]), GoalImage.seeded([3]), conf)
    assert res.reached and res.neurons.tolist() == [2, 3]


def test_beyond_the_latest_time_kept_is_max_waves_not_no_path():
    n = 30
    g = graph(n, [(i, i + 1, 1.0) for i in range(n - 1)])
    short = dataclasses.replace(CONF, max_waves=10, facility=0.0)  # 10 hops kept
    assert plan_weighted(g, StartImage.of(0), GoalImage.seeded([n - 1]), short).reason == "max_waves"
    assert plan_weighted(g, StartImage.of(0), GoalImage.seeded([n - 1]), CONF).reached
    # a goal seeded after the latest time kept
    late = GoalImage.seeded([1], np.array([50]))
    assert plan_weighted(g, StartImage.of(0), late, short).reason == "max_waves"
    # and no path is no path
    assert plan_weighted(g, StartImage.of(n - 1), GoalImage.seeded([0]), CONF).reason == "no_path"


def test_a_large_search_grows_its_entry_pool_and_matches_the_hop_count():
    n = 20000
    rng = np.random.default_rng(3)
    edges = [(i, i + 1, 1.0) for i in range(n - 1)] + [(int(a), int(b), 0.5) for a, b in
                                                       rng.integers(0, n, (3 * n, 2)) if a != b]
    g = graph(n, edges)
    s = Scratch(n)
    conf = dataclasses.replace(CONF, facility=0.0, max_waves=900)  # lambda / (max_waves + 1) > max F: hops decide
    w = plan_weighted(g, StartImage.of(0), GoalImage.seeded([n - 1]), conf, s)
    d = plan_default(g, StartImage.of(0), GoalImage.seeded([n - 1]), conf, s)
    assert w.reached and d.reached and len(w.neurons) == len(d.neurons) and w.touched > 4096
    assert s.clean


def test_bad_goal_images_are_refused_before_the_kernel():
    g = graph(3, [(0, 1, 1.0)])
    for bad in (GoalImage.seeded([5]), GoalImage.seeded([1], np.array([-1])),
                GoalImage(neurons=[1], seed_waves=[0], inhibited=np.zeros(7, bool))):
        with pytest.raises(ValueError):
            plan_weighted(g, StartImage.of(0), bad, CONF)


def _both_kernels(P: sp.csr_matrix, seeds: np.ndarray, ticks: np.ndarray, targets: np.ndarray, kappa: float,
                  limit: int, blocked: np.ndarray, max_weight: float):
    """(new, reference) weighted spreading on B.T = P: (status, hit, touched count, the touched
    neurons in order, their arrival ticks, the successor each came from)."""
    import weighted_reference as ref
    from reach.shared.planning import weighted_kernels as K
    n = P.shape[0]
    inv = 1.0 / max_weight
    mark = np.zeros(n, bool)
    mark[targets] = True
    out = []
    for new in (True, False):
        dist = np.full(n, K.UNREACHED, np.int32) if new else np.full(n, np.inf)
        via, touched = np.full(n, -1, np.int32), np.zeros(n, np.int32)
        if new:
            r = K.spread(P.indptr, P.indices, K.delays(P.data, kappa, inv), dist, via, touched, seeds, ticks,
                         blocked, mark, limit, K.ring_size(kappa))
        else:
            r = ref.spread(P.indptr, P.indices, P.data, dist, via, touched, seeds, ticks, blocked, mark, limit,
                           float(K.TICKS), kappa * K.TICKS, inv)
        t = touched[:r[2]]
        out.append((tuple(int(x) for x in r), t.tolist(), dist[t].astype(np.float64).tolist(), via[t].tolist()))
        (K.clear if new else ref.clear)(dist, via, touched, r[2])
        assert (via == -1).all() and ((dist == K.UNREACHED).all() if new else np.isinf(dist).all())
    return out


@pytest.mark.parametrize("kappa", [0.0, 1.0, 2.5, 25.0])
def test_the_kernel_does_what_the_kernel_before_it_did(kappa):
    """weighted_kernels.spread (precomputed delays, int32 ticks, array buckets) against the kernel
    it replaced (tests/weighted_reference.py): the same status, the same neurons touched in the
    same order, the same arrival ticks and the same successor for each, on synthetic bundle maps
    (graded goal groups, inhibited neurons, a tight time limit now and then) and random maps with
    many equal weights (ties); kappa 25 needs int32 delays."""
    from synth_maps import bundle_map, held_out_tasks
    from reach.shared.planning import weighted_kernels as K
    m = bundle_map(400, seed=4)
    S, G = held_out_tasks(m, 30, seed=5)
    P = PlanGraph(m.B).P
    assert K.delays(P.data, kappa, 1.0).dtype == (np.int32 if kappa > 20 else np.uint8)
    rng = np.random.default_rng(int(kappa * 10))
    fmax = float(m.B.data.max())
    cases = 0
    for k, (s, q) in enumerate(zip(S, G)):
        goal = np.unique(np.concatenate([[q], m.nearest(m.centres[rng.integers(0, m.centres.shape[0], 3)])]))
        seeds = goal.astype(np.int64)
        ticks = np.sort(rng.integers(0, 4, seeds.size)).astype(np.int64) * K.TICKS
        blocked = (rng.random(m.n) < 0.03) if k % 3 == 1 else np.zeros(0, bool)
        limit = int(400 * (1 + kappa) * K.TICKS) if k % 5 else int(20 * (1 + kappa) * K.TICKS)
        new, old = _both_kernels(P, seeds, ticks, np.array([s]), kappa, limit, blocked, fmax)
        assert new == old, k
        cases += new[0][2] > 100
    assert cases >= 10
    for seed in range(10):  # ties: weights from a few levels
        r = np.random.default_rng(seed)
        M = sp.random(300, 300, density=0.03, random_state=r, format="csr", dtype=np.float32)
        M.data = r.choice(np.array([0.25, 0.5, 1.0], np.float32), M.nnz)
        P = PlanGraph(M).P
        new, old = _both_kernels(P, np.array([299, 7], np.int64), np.array([0, 12], np.int64), np.array([0, 1]),
                                 kappa, 10**6, np.zeros(0, bool), 1.0)
        assert new == old, seed


def test_a_graph_keeps_the_delays_of_each_kappa():
    """PlanGraph.delays: computed once per matrix and kappa (read-only), refused for a matrix of
    another graph."""
    g = graph(4, [(0, 1, 1.0), (1, 2, 0.5), (2, 3, 0.25)])
    d = g.delays(g.cP, 1.0)
    assert g.delays(g.cP, 1.0) is d and not d.flags.writeable
    assert sorted(d.tolist()) == [12, 18, 21]  # 12 (1 + (1 - F / F_max)), rounded
    assert g.delays(g.cP, 0.0).tolist() == [12, 12, 12]
    with pytest.raises(ValueError, match="this graph"):
        g.delays(graph(4, [(0, 1, 1.0)]).cP, 1.0)
