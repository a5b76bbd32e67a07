"""The paper's four properties (III-B) on a LEARNED map, not a hand-built one.

A module fixture babbles a small eight-start dataset in this process (the oracle and the MuJoCo
sim, services.babbler.run.run_local) and learns a model from it (shared.learn.learn with a short
autoencoder budget); the tests then plan on that map (both modes) and run the closed loop
(shared/planning/closed_loop.py) against the sim:

1. no motion before the spreading activation reaches the start;
2. the planned path follows synapses (and, default mode, is a shortest one in synapse hops);
3. a goal that changes mid-way is sought instead of the old one; a goal that disappears stops
   the arm within a bounded number of steps;
4. a push mid-way (the sim reset to another start pose) is absorbed: the reach goes on and arrives.

Every assertion is on a measured quantity (hop distances by an independent BFS over B, B's
entries, hand distances in the sim), with thresholds set from the figures this map gave when the
tests were written (printed with ``pytest -s``), with a margin. The map is small (240 episodes,
the autoencoder capped at 600 updates: test RMSE ~0.065), so it is rougher than the full model:
the thresholds say so.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.sparse.csgraph import shortest_path

from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared.babbling import babble
from reach.shared import config
from reach.shared.body import features
from reach.shared.planning.closed_loop import ClosedLoopReacher, SimBody
from reach.shared.learning.learn import learn
from reach.shared.planning.reach_planner import ReachPlanner
from reach.shared.body.sim import Sim

from reach_pairs import draw_pairs

EPISODES, SEED = 240, 11
OVERRIDES = ["ae.max_updates=600"]
N_PAIRS = 12


@dataclasses.dataclass
class Learned:
    cfg: config.Config
    rp: ReachPlanner
    qs: np.ndarray  # (8, 5) start poses
    pairs: list[tuple[int, np.ndarray, np.ndarray, int]]  # (start, target, other target, other start)
    sim: Sim
    body: SimBody


@pytest.fixture(scope="module")
def learned(tmp_path_factory) -> Learned:
    cfg = config.load(overrides=OVERRIDES)
    home = tmp_path_factory.mktemp("learned")
    s = run_local(cfg, home, RunParams("train", EPISODES, 8, SEED))
    model = learn(DatasetStore(home, s.dataset).load(), cfg)
    rp = ReachPlanner(model, cfg.task.dt)
    qs = babble.start_poses(cfg, 8)
    pairs = draw_pairs(cfg, rp, N_PAIRS, seed=123)  # same draws as benchmarks/bench_closed_loop.py
    sim = Sim(cfg)
    return Learned(cfg, rp, qs, pairs, sim, SimBody(sim))


def goal_used(rp: ReachPlanner, target: np.ndarray, conf, plan) -> tuple[np.ndarray, np.ndarray]:
    """(idx, seeds or gamma) of the image of completion ``plan`` used: the configured one, or the
    widened one ReachPlanner.plan falls back to on no path (default mode)."""
    wide = dataclasses.replace(conf, goal_radius=conf.reach_tolerance, goal_seed_waves=int(round(
        conf.goal_seed_waves * conf.reach_tolerance / conf.goal_radius)))
    for c in (conf, wide):
        goal = rp.goal_of_target(target, c)
        idx, val = goal.neurons, (goal.seed_waves if goal.seed_waves is not None else goal.gamma)
        if np.array_equal(np.sort(idx), np.sort(plan.goal_neurons)):
            return idx, val
    raise AssertionError("the plan's goal group is neither the configured nor the widened image")


def hops_from(B, start: int) -> np.ndarray:
    """(N,) synapse hops from start along B (i -> j where B[i, j] > 0), inf where unreachable:
    an independent BFS (scipy), not the planner's wavefront."""
    return shortest_path(B, directed=True, unweighted=True, indices=[int(start)])[0]


# ------------------------------------------------------------------------------------------
# properties 1 and 2: planning on the learned map
# ------------------------------------------------------------------------------------------


def test_default_moves_only_after_the_wavefront_reached_the_start(learned):
    """Default mode: the start's activation wave (BFS: min over goal neurons of seed + hops)
    comes before the first move (first_move_update = waves run before it), and the recorded
    activity holds the start exactly once, at that wave. Spreading stops at the first wave that
    reaches the start image (ReachPlanner's 16 nearest movers) and then the start is activated
    by the last wave; only when no wave reaches that image does it run on (the planner's
    nearest-reachable fallback) and the start lies behind the last wave."""
    # the start image of 16 movers this test was written with: with the default 4, spreading on
    # this small map stopped at the start in 1 of 12 pairs, so the stopping branch went untested
    B, conf = learned.rp.model.B, dataclasses.replace(learned.cfg.plan, start_group=16)
    reached, stopped_at_start, no_path = 0, 0, 0
    for s0, g1, _, _ in learned.pairs:
        p = learned.rp.plan(conf, target=g1, start_joints=learned.qs[s0], record=True)
        res = p.result
        reached += res.reached
        start = int(res.neurons[0])
        idx, seeds = goal_used(learned.rp, g1, conf, p)
        wave_start = float(np.min(seeds + hops_from(B, start)[idx]))
        if res.reason == "no_path":  # never moved: the independent BFS must agree there is no path
            assert len(res.neurons) == 1 and res.first_move_update == -1
            assert not np.isfinite(wave_start), "the planner found no path where the BFS finds one"
            no_path += 1
            continue
        assert np.isfinite(wave_start), "the start cannot reach the goal, yet a plan moved"
        seen = [w for w, n, _ in res.beta_trace if start in set(n.tolist())]
        assert seen == [int(wave_start)], (seen, wave_start)
        assert res.first_move_update == res.waves > wave_start  # the wave reached it, then it moved
        assert max(w for w, _, _ in res.beta_trace) <= res.waves - 1
        stopped_at_start += res.waves - 1 == wave_start
    print(f"\ndefault: {reached}/{len(learned.pairs)} reached ({no_path} no path), spreading stopped at the "
          f"start in {stopped_at_start}")
    # 12 of 12 when written; 11 of 12 with numpy 2.4 / scipy 1.17 (one start image of this small
    # map has no path to its goal: a never-babbled start's problem, not property 1's)
    assert reached >= len(learned.pairs) - 2
    assert stopped_at_start >= len(learned.pairs) // 3  # 7 of 12 when written


def test_compiled_default_mode_equals_the_numpy_reference_on_the_learned_map(learned):
    """The compiled wavefront and walk (shared/planning/kernels.py) give the neuron paths, reasons,
    waves and touched counts of the numpy code they replaced (tests/unit/test_planning_kernels.py's
    reference), on the start images and goal images ReachPlanner makes on a learned map (the
    configured goal image and the widened one it re-plans with after no path)."""
    from test_planning_kernels import ref_plan
    from reach.shared.planning import Scratch, StartImage, plan_default, plan_weighted
    rp, conf = learned.rp, learned.cfg.plan
    wide = dataclasses.replace(conf, goal_radius=conf.reach_tolerance, goal_seed_waves=int(round(
        conf.goal_seed_waves * conf.reach_tolerance / conf.goal_radius)))
    from reach.shared.planning import PlanGraph
    scratch, moved = Scratch(rp.graph.n), 0
    whole = PlanGraph(rp.model.B, compact=False)
    assert rp.graph.nc == rp.model.connected.size < whole.nc == rp.graph.n
    for s0, g1, g2, s1 in learned.pairs:
        for q, target in ((learned.qs[s0], g1), (learned.qs[s1], g2)):
            starts = rp.start_group(q, None, conf.start_group * conf.start_fallback)
            for c in (conf, wide):
                goal = rp.goal_of_target(target, c)
                r = plan_default(rp.graph, StartImage.of(starts), goal, c, scratch)
                path, reason, waves, touched = ref_plan(rp.graph, starts, goal, c)
                assert (r.neurons.tolist(), r.reason, r.waves, r.touched) == (list(path), reason, waves, touched)
                # the compact map (the planner's) and the whole map plan the same, neuron for neuron
                w = plan_default(whole, StartImage.of(starts), goal, c, scratch)
                assert (w.neurons.tolist(), w.reason, w.waves, w.touched) == (r.neurons.tolist(), r.reason, r.waves,
                                                                              r.touched)
                wc, ww = (plan_weighted(gr, StartImage.of(starts), goal, c, scratch, record=True) for gr in (rp.graph, whole))
                assert (wc.neurons.tolist(), wc.reason, wc.waves, wc.touched) == (ww.neurons.tolist(), ww.reason,
                                                                                  ww.waves, ww.touched)
                assert len(wc.beta_trace) == len(ww.beta_trace)
                assert all(np.array_equal(a, b) for x, y in zip(wc.beta_trace, ww.beta_trace) for a, b in zip(x[1:], y[1:]))
                moved += r.steps > 0
    assert moved >= len(learned.pairs)  # plans that move: the walks are compared, not only the waves
    assert scratch.clean


# How many plans must move for the test to mean anything. Faithful mode's single goal neuron (the
# paper's, issue 10) leaves most starts of this small map without a path (1 of 12 moved when
# written, 0 of 12 after the numpy and scipy builds changed the map's bits on 2026-12-20); the
# graded group of faithful-group moved in more than 3. The faithful modes get FAITHFUL_EXTRA more
# pairs (faithful_pairs), so that a few of them move on any map.
MIN_MOVED = {"faithful": 1, "faithful-group": 3}
FAITHFUL_EXTRA = 36


def faithful_pairs(learned: Learned, mode: str) -> list:
    """learned.pairs, and for the faithful modes FAITHFUL_EXTRA more drawn alike (another seed)."""
    if not mode.startswith("faithful"):
        return learned.pairs
    if not hasattr(learned, "_extra"):
        learned._extra = draw_pairs(learned.cfg, learned.rp, FAITHFUL_EXTRA, seed=321)
    return learned.pairs + learned._extra


@pytest.mark.parametrize("mode", ["faithful", "faithful-group"])
def test_faithful_first_move_not_before_the_activity_can_have_reached(learned, mode):
    """Faithful modes (eq. 3, K updates per step): after t updates beta is non-zero only within
    t - 1 hops of the goal, so a move needs first_move_update >= the start's hop distance to the
    goal group (BFS). Plans that never move are allowed (the paper's failure modes), but some
    must move for the test to mean anything."""
    B = learned.rp.model.B
    conf = dataclasses.replace(learned.cfg.plan, mode=mode)
    moved = []
    for s0, g1, _, _ in faithful_pairs(learned, mode):
        p = learned.rp.plan(conf, target=g1, start_joints=learned.qs[s0])
        res = p.result
        idx, gamma = goal_used(learned.rp, g1, conf, p)
        hop = float(np.min(hops_from(B, int(res.neurons[0]))[idx[gamma > 0]]))
        if len(res.neurons) > 1:
            assert res.first_move_update >= hop, (res.first_move_update, hop)
            moved.append((res.first_move_update, hop))
        else:
            assert res.first_move_update == -1
    print(f"\n{mode} (first_move_update, hops):", moved)
    assert len(moved) >= MIN_MOVED[mode]


@pytest.mark.parametrize("mode", ["default", "faithful", "faithful-group"])
def test_planned_paths_follow_synapses(learned, mode):
    """Every move a -> b of a plan is a synapse (B[a, b] > 0); default mode's path is also a
    shortest one in synapse hops between its ends (BFS)."""
    B = learned.rp.model.B
    conf = dataclasses.replace(learned.cfg.plan, mode=mode)
    moves = 0
    for s0, g1, _, _ in faithful_pairs(learned, mode):
        p = learned.rp.plan(conf, target=g1, start_joints=learned.qs[s0])
        path = p.neurons
        if mode == "default" and p.reason == "no_path":  # counted in the test above; BFS agrees
            continue
        if mode == "default":
            assert p.reached and int(path[-1]) in set(p.goal_neurons.tolist())
        for a, b in zip(path[:-1], path[1:]):
            assert B[int(a), int(b)] > 0, f"move {a} -> {b} is no synapse"
        moves += len(path) - 1
        if mode == "default":
            assert len(path) - 1 == hops_from(B, int(path[0]))[int(path[-1])]
    assert moves > 5 * len(learned.pairs) if mode == "default" else moves > 0


# ------------------------------------------------------------------------------------------
# properties 3 and 4: the closed loop against the sim
# ------------------------------------------------------------------------------------------


def _reach(L: Learned, s0: int, g1: np.ndarray, event=None, at: int = 10**9):
    """Closed loop from start pose s0 to g1; ``event(reacher)`` runs before step ``at``.
    Returns (trace, final hand (3,), the hand when the event happened or None)."""
    L.sim.reset(L.qs[s0])
    cl = ClosedLoopReacher(L.rp, L.cfg.plan, L.cfg.task.dt, L.cfg.loop)
    cl.set_target(g1)
    seen = {}

    def on_step(k, c):
        if k == at and event is not None:
            seen["hand"] = L.sim.state().hand.copy()
            event(c)

    tr = cl.run(L.body.sense, L.body.act, 300, on_step, rest=L.body.rest)
    return tr, L.sim.state().hand.copy(), seen.get("hand")


def _midway(L: Learned, s0: int, g1: np.ndarray) -> int:
    tr, _, _ = _reach(L, s0, g1)
    assert tr.status == "arrived"
    return max(2, len(tr.events) // 2)


def test_closed_loop_seeks_a_goal_changed_mid_way(learned):
    """Goal switched half-way (by the unperturbed run's length): the arm ends near the new goal,
    much nearer it than the old one. Measured when written (these 12 pairs): all arrived,
    d_old / d_new >= 7.8, d_new median 1.6 cm, max 3.5 cm (40 pairs: >= 7.2, 1.3, 3.5; without
    the loop's re-entry one of them ended 30 cm off, believing itself at the new goal)."""
    d_new, ratio = [], []
    for s0, g1, g2, _ in learned.pairs:
        mid = _midway(learned, s0, g1)
        tr, hand, _ = _reach(learned, s0, g1, lambda c: c.set_target(g2), mid)
        assert tr.status == "arrived"
        d_new.append(np.linalg.norm(hand - g2))
        ratio.append(np.linalg.norm(hand - g1) / d_new[-1])
    d_new, ratio = np.array(d_new), np.array(ratio)
    print(f"\nswitch: d_new cm median {100 * np.median(d_new):.2f} max {100 * d_new.max():.2f}; "
          f"d_old/d_new min {ratio.min():.1f}")
    assert (ratio > 3.0).all()
    assert np.median(d_new) < 0.025 and d_new.max() < 0.06


def test_closed_loop_stops_when_the_goal_is_removed(learned):
    """Goal removed half-way: at most release_steps - 1 = 2 more moves, the loop stops within 3
    steps with no goal, and the arm is at rest (the hand moves < 1 mm over a further 1 s hold).
    Measured when written: 2 moves in 12/12 (40/40 on 40 pairs), hand travel after the removal
    median 2.7, max 5.6 cm (the arm was moving at speed), hold drift < 0.01 mm."""
    L = learned
    travel = []
    for s0, g1, _, _ in L.pairs:
        mid = _midway(L, s0, g1)
        tr, hand, at_event = _reach(L, s0, g1, lambda c: c.set_target(None), mid)
        after = [e for e in tr.events if e.step >= mid]
        assert tr.status == "no_goal" and at_event is not None
        assert sum(e.next is not None for e in after) <= 2
        assert len(after) <= 3
        travel.append(np.linalg.norm(hand - at_event))
        assert travel[-1] < 0.12
        q = L.sim.state().q
        L.sim.execute(np.tile(np.concatenate([q, np.zeros(5)]), (21, 1)))
        assert np.linalg.norm(L.sim.state().hand - hand) < 1e-3
    print(f"\nvanish: hand travel after the removal median {100 * np.median(travel):.1f} max {100 * max(travel):.1f} cm")


def test_closed_loop_absorbs_a_push(learned):
    """Pushed half-way (the sim reset to another start pose): the loop notices (a relocalisation
    after the push), reads the pushed pose as a neuron that predicts it, goes on from there and
    arrives. Measured when written (these 12 pairs): 12 arrived, all within 3 cm, median 1.2 cm,
    max 1.8 cm; read-out error at the pushed pose median 0.064, max 0.227 rad (0.61 / 1.27 with
    the sensed state ignored after the start: the arm is then dragged back to its old path and
    still arrives, so arrival alone would not show property 4). 40 pairs: 40 arrived, 35 within
    2 cm, max 5.0 cm; the open-loop plan 25/40 within 2 cm (this small map's decoder floor)."""
    L = learned
    d, arrived, err = [], 0, []
    for s0, g1, _, s1 in L.pairs:
        mid = _midway(L, s0, g1)
        pushed = {}

        def push(c, s1=s1):
            # the drawn start pose, or the next one where the arm already passes near it (a reset
            # by 0.05 rad is no push: one of these pairs with plan.goal_radius = 0.005)
            q = L.sim.state().q
            far = next(i % len(L.qs) for i in range(s1, s1 + len(L.qs)) if np.max(np.abs(L.qs[i % len(L.qs)] - q)) > 0.15)
            pushed["q"] = L.qs[far]
            L.sim.reset(L.qs[far])

        tr, hand, at_event = _reach(L, s0, g1, push, mid)
        assert at_event is not None
        reloc = [e for e in tr.events if e.step >= mid and e.relocalised]
        assert reloc and reloc[0].step == mid, "the push went unnoticed"
        # the loop goes on from where it was pushed: the neuron it reads there predicts that pose
        # (start poses lie >= 0.18 rad apart), instead of dragging the arm back to its old path
        rows = L.rp.row([reloc[0].current])
        err.append(float(np.max(np.abs(L.rp.model.decoded[rows[0], features.Q] - pushed["q"]))))
        arrived += tr.status == "arrived"
        d.append(np.linalg.norm(hand - g1))
    d, err = np.array(d), np.array(err)
    print(f"\npush: {arrived}/{len(d)} arrived, within 3 cm {np.mean(d < 0.03):.2f}, median {100 * np.median(d):.2f} cm, "
          f"max {100 * d.max():.2f} cm; read-out error at the pushed pose median {np.median(err):.3f} max {err.max():.3f} rad")
    # 0.064 / 0.227 when written, 0.034 / 0.418 on today's fresh install; 0.61 / 1.27 when ignored
    assert np.median(err) < 0.15 and err.max() < 0.6
    assert arrived == len(d)
    assert np.mean(d < 0.03) >= 0.75 and np.median(d) < 0.025


def test_corrective_submovements_shrink_the_seen_error(learned):
    """After the open-loop plan, corrections planned from the map alone (its neurons' decoded
    joints and hands, shared/planning/corrections.py) bring the hand much nearer the target, using
    only what the sim reports (no kinematic model). Measured when written (these 12 pairs): main
    move median 1.65 cm, after corrections median 0.025 cm (max 3.98 cm: a reach the small map's
    local fit could not improve), 3.6 submovements on average, none ended farther than before."""
    from reach.shared.planning.corrections import Corrector
    L = learned
    corr = Corrector(L.rp.model, L.cfg.correct, L.cfg.task.dt)
    before, after, subs = [], [], []
    for s0, g1, _, _ in L.pairs:
        rp = L.rp.plan(L.cfg.plan, target=g1, start_joints=L.qs[s0])
        ex = L.sim.execute(rp.commands, start=rp.commands[0, :5])

        def execute(cmd):
            e = L.sim.execute(cmd)  # from where the arm rests, no reset: the body as it is
            return e.final_q, e.final_hand

        tr = corr.run(ex.final_q, ex.final_hand, g1, execute)
        before.append(np.linalg.norm(ex.final_hand - g1))
        after.append(np.linalg.norm(L.sim.state().hand - g1))
        subs.append(tr.n)
        assert abs(tr.final_error_m - after[-1]) < 1e-9  # the trace reports what the sim shows
        assert tr.n <= L.cfg.correct.budget + 1
    before, after = np.array(before), np.array(after)
    print(f"\ncorrections: main median {100 * np.median(before):.2f} cm -> {100 * np.median(after):.3f} cm, "
          f"max {100 * after.max():.3f} cm, submovements mean {np.mean(subs):.1f}")
    assert (after <= before + 1e-9).all()
    assert np.median(after) < min(0.005, np.median(before) / 3)


def test_read_out_among_the_goals_active_neurons_equals_their_own_tree(learned):
    """The read-out's nearest active neurons come from the tree of all connected neurons (no tree
    built per goal); they are the ones the active neurons' own tree gives, for states near the
    goal, far from it, and for a goal whose activity covers little of the map."""
    from scipy.spatial import cKDTree
    L = learned
    rng = np.random.default_rng(5)
    paths: set[bool] = set()
    for s0, g1, _, _ in L.pairs[:4]:
        for waves in (L.cfg.plan.max_waves, 2):
            cl = ClosedLoopReacher(L.rp, dataclasses.replace(L.cfg.plan, max_waves=waves), L.cfg.task.dt, L.cfg.loop)
            cl.set_target(g1)
            if not cl.active.size:
                continue
            own = cKDTree(cl._sens_pred[L.rp.row(cl.active)])
            rows = rng.integers(0, len(cl._sens_pred), 40)
            for x in cl._sens_pred[rows] + rng.normal(0, 0.02, (40, cl._sens_pred.shape[1])):
                k = min(16, cl.active.size)
                d, n = cl._nearest_active(x, k)
                _, i = cl._connected_tree().query(x, k=min(64 * k, len(cl._active_row)))
                paths.add(bool(cl._active_row[i].sum() >= k))  # True: no tree of their own was needed
                d0, j0 = own.query(x, k=k)
                np.testing.assert_allclose(d, np.atleast_1d(d0), rtol=0, atol=1e-12)
                assert set(n.tolist()) == set(cl.active[np.atleast_1d(j0)].tolist())
    assert paths == {True, False}  # both ways were checked
