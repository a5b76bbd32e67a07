"""Planner core (shared/planning: modes, wavefront, eq. 3, closed loop) on small hand-built maps:
the paper's four properties (III-B) for the default and the faithful mode, eq. 3's stability,
K's effect, no_path.

Maps use the index convention of shared/learning/model.py: B[i, j] > 0 means j fired right after i
(an edge i -> j; the successors of r are row r of B).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import shortest_path

from reach.shared.config import PlanConf
from reach.shared.planning import (ClosedLoop, GoalImage, PlanGraph, Scratch, StartImage, plan, plan_default, plan_faithful,
                                   spread_step, spread_step_semi_implicit)

CONF = PlanConf()


# ------------------------------------------------------------------------------------------
# hand-built maps
# ------------------------------------------------------------------------------------------


def edges(n: int, pairs: list[tuple[int, int]] | np.ndarray, w: float | np.ndarray = 1.0) -> sp.csr_matrix:
    """B (n, n) float32 with B[i, j] = w for every edge i -> j (j fires right after i)."""
    p = np.asarray(pairs, np.int64).reshape(-1, 2)
    w = np.broadcast_to(np.asarray(w, np.float32), (len(p),))
    return sp.csr_matrix((w, (p[:, 0], p[:, 1])), shape=(n, n), dtype=np.float32)


def chain(L: int) -> sp.csr_matrix:
    """0 -> 1 -> ... -> L-1."""
    return edges(L, [(i, i + 1) for i in range(L - 1)])


def chain_with_branch() -> sp.csr_matrix:
    """0 -> ... -> 9 and a dead-end branch 4 -> 10 -> 11 -> 12."""
    return edges(13, [(i, i + 1) for i in range(9)] + [(4, 10), (10, 11), (11, 12)])


def y_map() -> sp.csr_matrix:
    """Stem 0 -> 1 -> 2 -> 3, bundle A 3 -> 4 -> 5 -> 6, bundle B 3 -> 7 -> 8 -> 9."""
    return edges(10, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (3, 7), (7, 8), (8, 9)])


def grid(chains: int = 4, L: int = 10) -> tuple[sp.csr_matrix, callable]:
    """Parallel chains k = 0..chains-1 of length L (node(k, t) = k L + t, weight 1) with cross
    links (k, t) -> (k +- 1, t + 1) of weight 0.5."""
    node = lambda k, t: k * L + t  # noqa: E731
    p, w = [], []
    for k in range(chains):
        for t in range(L - 1):
            p.append((node(k, t), node(k, t + 1)))
            w.append(1.0)
            for dk in (-1, 1):
                if 0 <= k + dk < chains:
                    p.append((node(k, t), node(k + dk, t + 1)))
                    w.append(0.5)
    return edges(chains * L, p, np.array(w)), node


def hub_map(n_branches: int = 100, lead: int = 16) -> tuple[sp.csr_matrix, int, int]:
    """c0 -> ... -> c_{lead-1} -> h -> a_1..a_n -> g: a hub h with summed weights n_branches.
    Returns (B, start c0, goal g)."""
    h = lead
    a = np.arange(lead + 1, lead + 1 + n_branches)
    g = lead + 1 + n_branches
    p = [(i, i + 1) for i in range(lead)] + [(h, int(x)) for x in a] + [(int(x), g) for x in a]
    return edges(g + 1, p), 0, g


def assert_follows_synapses(B: sp.csr_matrix, path: np.ndarray) -> None:
    """Property 2's precondition: every move (a, b) is a synapse a -> b (B[a, b] > 0)."""
    for a, b in zip(path[:-1], path[1:]):
        assert B[a, b] > 0, f"move {a} -> {b} is no synapse"


def hops(B: sp.csr_matrix, start: int, goal: int) -> float:
    return shortest_path(B, directed=True, unweighted=True, indices=[start])[0, goal]


def single(goal: int) -> GoalImage:
    """Default mode's single goal neuron (seed wave 0)."""
    return GoalImage.seeded([goal])


def graded(goal: int) -> GoalImage:
    """Faithful mode's single goal neuron (gamma 1)."""
    return GoalImage.graded([goal])


start = StartImage.of


# ------------------------------------------------------------------------------------------
# conventions and eq. 3
# ------------------------------------------------------------------------------------------


def test_successors_are_row_r_of_B():
    B = y_map()
    g = PlanGraph(B)
    assert sorted(g.successors(3)[0].tolist()) == [4, 7]
    assert g.successors(6)[0].size == 0
    assert sorted(g.P.indices[g.P.indptr[3]:g.P.indptr[4]].tolist()) == [2]  # predecessors of 3


def test_spread_step_is_eq3():
    rng = np.random.default_rng(0)
    B = sp.random(30, 30, density=0.1, random_state=1, format="csr", dtype=np.float64)
    beta, gamma = rng.uniform(0, 1, 30), np.zeros(30)
    gamma[3] = 1.0
    want = beta + 0.1 * (B.toarray() @ beta + gamma) * (1 - beta) - beta / 1e3
    np.testing.assert_allclose(spread_step(B, beta, gamma, 0.1, 1e3), want, rtol=1e-12)


def test_semi_implicit_same_fixed_point_and_bounded():
    B, _, _ = hub_map(100)
    B = B.astype(np.float64)
    gamma = np.zeros(B.shape[0])
    gamma[-1] = 1.0
    beta = np.zeros_like(gamma)
    for _ in range(3000):
        beta = spread_step_semi_implicit(B, beta, gamma, 0.1, 1e3)
        assert (beta >= 0).all() and (beta < 1).all()
    # the fixed point of eq. 3: eta (B beta + gamma)(1 - beta) = beta / tau
    u = B @ beta + gamma
    np.testing.assert_allclose(0.1 * u * (1 - beta), beta / 1e3, atol=1e-9)


# ------------------------------------------------------------------------------------------
# property 1: no motion before the spreading activation reaches the start
# ------------------------------------------------------------------------------------------


def test_faithful_first_move_only_once_activation_reaches():
    L = 10
    r = plan_faithful(chain(L), start(0), graded(L - 1), CONF, record=True)
    assert r.reached and r.reason == "goal"
    # after t updates beta is non-zero within t - 1 hops of the goal: the start's successor (L-2
    # hops away) first gets beta > 0 at update L - 1, i.e. at step L - 2 with K = 1
    assert r.first_move_step == L - 2 and r.first_move_update == L - 1
    for step, idx, beta in r.beta_trace:
        active_successor = 1 in set(idx[beta > 0].tolist())
        assert active_successor == (step >= r.first_move_step)
    assert r.neurons.tolist() == list(range(L))


def test_default_moves_only_after_wave_reached_start_and_stops_spreading_there():
    # chain 0..14, start 5: spreading must stop at 5 and never touch 0..4
    B = chain(15)
    r = plan_default(B, start(5), single(14), CONF, record=True)
    assert r.reached and r.neurons.tolist() == list(range(5, 15))
    waves = {int(i): w for w, idx, _ in r.beta_trace for i in idx}
    assert waves[5] == max(waves.values()) == 9  # the start is reached by the last wave
    assert set(waves) == set(range(5, 15))  # nothing beyond the start was activated
    assert r.first_move_update == r.waves == 10 and r.touched == 10


def test_closed_loop_waits_until_wave_reaches_current():
    loop = ClosedLoop(chain(10), CONF, waves_per_step=1)
    loop.set_goal(single(9))
    outs = []
    for _ in range(9):
        outs.append(loop.step(0))
        assert outs[-1] is None and loop.status == "waiting"
    assert loop.step(0) == 1 and loop.status == "moving"  # the 10th wave reached neuron 0


def test_beta_keeps_a_gradient():
    """Default beta rises strictly towards the goal along the whole path (no saturation)."""
    B, node = grid()
    g = PlanGraph(B)
    loop = ClosedLoop(g, CONF)
    loop.set_goal(single(node(0, 9)))
    assert loop.step(node(3, 0)) is not None
    beta = loop.beta(np.array([node(3, t) for t in range(10)]))
    assert (np.diff(beta[beta > 0]) > 0).all()


# ------------------------------------------------------------------------------------------
# property 2: paths follow synapses and are good
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["chain", "branch", "y", "grid"])
def test_paths_follow_synapses_both_modes(name):
    if name == "chain":
        B, s, goal = chain(12), 0, 11
    elif name == "branch":
        B, s, goal = chain_with_branch(), 0, 9
    elif name == "y":
        B, s, goal = y_map(), 0, 9
    else:
        B, node = grid()
        s, goal = node(0, 0), node(3, 9)
    d = plan_default(B, start(s), single(goal), CONF)
    f = plan_faithful(B, start(s), graded(goal), CONF)
    for r in (d, f):
        assert r.neurons[0] == s
        assert_follows_synapses(B, r.neurons)
    assert d.reached and d.neurons[-1] == goal
    assert d.steps == hops(B, s, goal)  # shortest in synapse hops
    if name == "branch":
        assert 10 not in d.neurons.tolist()  # the dead-end branch is never entered


def test_default_prefers_bundle_centre_among_equally_short_paths():
    """Equal hop counts: F[r, n] breaks the tie (the weight 1 chain over weight 0.5 cross links)."""
    B, node = grid(chains=3, L=6)
    r = plan_default(B, start(node(1, 0)), single(node(1, 5)), CONF)
    assert r.neurons.tolist() == [node(1, t) for t in range(6)]


def test_graded_goal_group_ends_at_the_neuron_nearest_the_target():
    # group {6 (seed 0, at the target), 9 (seed 2, at the rim)} on the chain 0..9: the walk takes
    # the target neuron and does not go on to the rim
    r = plan_default(chain(10), start(0), GoalImage.seeded([6, 9], [0, 2]), CONF)
    assert r.reached and r.neurons[-1] == 6
    # the target neuron 9 three hops behind a rim neuron 6: with seed 3 at the rim the wave from
    # 9 arrives at 6 as early as its own seed, so the walk goes on inside the group to 9 ...
    r = plan_default(chain(10), start(0), GoalImage.seeded([6, 9], [3, 0]), CONF)
    assert r.reached and r.neurons[-1] == 9
    # ... with seed 2 the rim neuron fires first: entering the group there counts as arrival
    r = plan_default(chain(10), start(0), GoalImage.seeded([6, 9], [2, 0]), CONF)
    assert r.reached and r.neurons[-1] == 6


def test_default_reaches_whenever_a_path_exists():
    """Random sparse digraphs: reached iff a directed path exists, in the fewest hops."""
    rng = np.random.default_rng(3)
    g_conf = dataclasses.replace(CONF, max_waves=1000)
    for trial in range(20):
        n = 60
        m = int(rng.integers(60, 140))
        pairs = rng.integers(0, n, (m, 2))
        pairs = pairs[pairs[:, 0] != pairs[:, 1]]
        B = edges(n, pairs, rng.uniform(0.1, 1.0, len(pairs)))
        B.sum_duplicates()
        B.data = np.minimum(B.data, 1.0)
        g, scratch = PlanGraph(B), Scratch(n)
        D = shortest_path(B, directed=True, unweighted=True)
        for s, goal in rng.integers(0, n, (15, 2)):
            r = plan_default(g, start(int(s)), single(int(goal)), g_conf, scratch)
            if np.isfinite(D[s, goal]):
                assert r.reached and r.steps == D[s, goal], (trial, s, goal)
                assert_follows_synapses(B, r.neurons)
            else:
                assert not r.reached and r.reason == "no_path" and r.steps == 0
        assert scratch.clean  # scratch left clean


def test_no_path_reported():
    B = edges(8, [(0, 1), (1, 2), (2, 3), (4, 5), (5, 6), (6, 7)])  # two disconnected chains
    d = plan_default(B, start(0), single(7), CONF)
    f = plan_faithful(B, start(0), graded(7), CONF)
    assert (d.reason, f.reason) == ("no_path", "no_path")
    assert not d.reached and not f.reached and d.neurons.tolist() == [0] == f.neurons.tolist()
    # the goal is upstream of the start: no path either
    assert plan_default(B, start(3), single(0), CONF).reason == "no_path"


def test_default_max_waves():
    r = plan_default(chain(30), start(0), single(29), dataclasses.replace(CONF, max_waves=10))
    assert r.reason == "max_waves" and not r.reached


def test_default_walk_is_not_bounded_by_max_step():
    """The paper's 80 steps do not cap the default walk: its length is known from the waves."""
    r = plan_default(chain(150), start(0), single(149), CONF)
    assert r.reached and r.steps == 149


# ------------------------------------------------------------------------------------------
# spread_per_step K, stability
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("K", [1, 2, 5])
def test_faithful_K_sets_first_move_and_success(K):
    """Chain of 50: the first move comes after ~49 / K steps; with K = 1 the walk (49 moves) does
    not fit the remaining 80 - 48 steps, with K >= 2 it does."""
    L = 50
    conf = dataclasses.replace(CONF, spread_per_step=K)
    r = plan_faithful(chain(L), start(0), graded(L - 1), conf)
    assert r.first_move_step == math.ceil((L - 1) / K) - 1
    assert r.reached == (K >= 2)
    assert r.reason == ("goal" if K >= 2 else "max_step")
    assert r.waves == K * r.steps


def test_faithful_explicit_diverges_on_a_hub_default_does_not():
    B, s, goal = hub_map(100)  # summed weights at the hub 100 > 2 / eta_B = 20
    f = plan_faithful(B, start(s), graded(goal), CONF)
    assert f.reason == "diverged" and not f.reached
    si = plan_faithful(B, start(s), graded(goal), CONF, scheme="semi_implicit")
    assert si.reason != "diverged"
    d = plan_default(B, start(s), single(goal), CONF)
    assert d.reached and d.steps == hops(B, s, goal)
    assert_follows_synapses(B, d.neurons)


def test_faithful_restriction_is_exact():
    """The faithful plan on the sub-map within K * max_step hops equals the plan on the whole map
    spread densely (the restriction is not an approximation)."""
    B, node = grid(chains=3, L=8)
    goal, s = node(2, 7), node(0, 0)
    conf = dataclasses.replace(CONF, max_step=40)
    r = plan_faithful(B, start(s), graded(goal), conf, record=True)
    # dense reference of Alg. 2
    Bd = B.astype(np.float64)
    beta, gam = np.zeros(B.shape[0]), np.zeros(B.shape[0])
    gam[goal] = 1.0
    cur, path, fired = s, [s], {s}
    for _ in range(conf.max_step):
        if cur == goal:
            break
        beta = spread_step(Bd, beta, gam, conf.eta_B, conf.tau_B)
        row = B.getrow(cur)
        cand = [(conf.lam * beta[n] + w, -n) for n, w in zip(row.indices, row.data) if beta[n] > 0 and n not in fired]
        if cand:
            cur = -max(cand)[1]
            path.append(cur)
            fired.add(cur)
    assert r.neurons.tolist() == path


# ------------------------------------------------------------------------------------------
# property 3: the goal changes or disappears
# ------------------------------------------------------------------------------------------


def run_loop(loop: ClosedLoop, current: int, max_steps: int = 100) -> list[int]:
    path = [current]
    for _ in range(max_steps):
        n = loop.step(path[-1])
        if n is None:
            break
        path.append(n)
    return path


def test_closed_loop_turns_to_a_new_goal():
    B = y_map()
    loop = ClosedLoop(B, CONF)
    loop.set_goal(single(6))  # bundle A
    cur = 0
    for _ in range(2):
        cur = loop.step(cur)
    assert cur == 2
    loop.set_goal(single(9))  # bundle B, decided before the fork
    path = run_loop(loop, cur)
    assert path == [2, 3, 7, 8, 9] and loop.status == "arrived"


def test_closed_loop_new_goal_on_grid_after_the_old_bundle_was_entered():
    B, node = grid()
    loop = ClosedLoop(B, CONF)
    loop.set_goal(single(node(0, 9)))
    path = [node(0, 0)]
    for _ in range(4):
        path.append(loop.step(path[-1]))
    assert all(p in [node(0, t) for t in range(10)] for p in path)
    loop.set_goal(single(node(3, 9)))  # still reachable over the cross links
    rest = run_loop(loop, path[-1])
    assert rest[-1] == node(3, 9) and loop.status == "arrived"
    full = path + rest[1:]
    assert_follows_synapses(B, np.array(full))
    assert len(rest) - 1 == hops(B, path[-1], node(3, 9))


def test_closed_loop_stops_when_the_goal_is_removed():
    loop = ClosedLoop(chain(40), CONF, release_steps=3)
    loop.set_goal(single(39))
    cur = 0
    for _ in range(5):
        cur = loop.step(cur)
    loop.set_goal(None)
    moves = 0
    for _ in range(10):
        n = loop.step(cur)
        if n is None:
            break
        cur, moves = n, moves + 1
    assert n is None and moves <= 2  # within release_steps - 1 moves
    assert loop.step(cur) is None and loop.status == "no_goal"
    assert (loop.beta(np.arange(40)) == 0).all()


def test_closed_loop_without_goal_does_nothing():
    loop = ClosedLoop(chain(5), CONF)
    assert loop.step(0) is None and loop.status == "no_goal"


def test_closed_loop_new_goal_unreachable_stops():
    loop = ClosedLoop(y_map(), CONF)
    loop.set_goal(single(6))
    cur = 0
    for _ in range(5):
        cur = loop.step(cur)
    assert cur == 5
    loop.set_goal(single(9))  # bundle B cannot be reached from inside bundle A
    assert loop.step(cur) is None and loop.status == "no_path"


# ------------------------------------------------------------------------------------------
# property 4: perturbations
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("push", ["sideways", "back", "beyond"])
def test_closed_loop_continues_after_a_perturbation(push):
    B, node = grid(chains=4, L=12)
    goal = node(0, 11)
    loop = ClosedLoop(B, CONF)
    loop.set_goal(single(goal))
    start = node(0, 2)
    cur = start
    for _ in range(4):
        cur = loop.step(cur)
    assert cur == node(0, 6)
    pushed = {"sideways": node(3, 5),  # onto another bundle
              "back": node(0, 3),  # back over neurons that already fired (refractory)
              "beyond": node(2, 0)}[push]  # upstream of the start: the wavefront had not got there
    rest = run_loop(loop, pushed)
    assert rest[-1] == goal and loop.status == "arrived"
    assert_follows_synapses(B, np.array(rest))
    assert len(rest) - 1 == hops(B, pushed, goal)  # the best available path from the new state


def test_closed_loop_matches_plan_default_without_perturbation():
    B, node = grid()
    g = PlanGraph(B)
    r = plan_default(g, start(node(2, 0)), single(node(0, 9)), CONF)
    loop = ClosedLoop(g, CONF)
    loop.set_goal(single(node(0, 9)))
    assert run_loop(loop, node(2, 0)) == r.neurons.tolist()


def test_plan_dispatch():
    B = chain(6)
    assert plan(B, start(0), single(5), CONF).mode == "default"
    assert plan(B, start(0), graded(5), dataclasses.replace(CONF, mode="faithful")).mode == "faithful/explicit"


def test_synthetic_bundle_map_default_reaches_every_reachable_goal():
    """A small map shaped like the learned one (tests/synth_maps.py): shared-start hubs with
    summed weights far above 2 / eta_B, held-out goals."""
    from synth_maps import bundle_map, held_out_tasks

    m = bundle_map(300, seed=2)
    g = PlanGraph(m.B)
    assert np.asarray(m.B.sum(1)).max() > 2 / CONF.eta_B
    S, G = held_out_tasks(m, 25, seed=5)
    D = shortest_path(m.B, directed=True, unweighted=True, indices=np.unique(S))
    row = {s: k for k, s in enumerate(np.unique(S))}
    n_path = 0
    for s, q in zip(S, G):
        r = plan_default(g, start(int(s)), single(int(q)), CONF)
        d = D[row[s], q]
        assert r.reached == np.isfinite(d)
        if r.reached:
            n_path += 1
            assert r.steps == d
            assert_follows_synapses(m.B, r.neurons)
    assert n_path >= 15


def test_closed_loop_read_only_views():
    """What the body around the loop may read: has_goal, releasing, wave_of, active_neurons."""
    loop = ClosedLoop(chain(6), CONF)
    assert not loop.has_goal and not loop.releasing and loop.wave_of(0) == -1
    assert loop.active_neurons(CONF.max_waves).size == 0
    loop.set_goal(single(5))
    assert loop.has_goal and not loop.releasing
    assert loop.active_neurons(CONF.max_waves).tolist() == [0, 1, 2, 3, 4, 5]
    assert loop.wave_of(np.array([5, 3, 0])).tolist() == [0, 2, 5] and loop.wave_of(1) == 4
    loop.set_goal(None)
    assert loop.releasing and loop.has_goal
