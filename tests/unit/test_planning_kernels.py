"""The compiled wavefront and walk (shared/planning/kernels.py) give bit-identical plans to the
numpy implementation they replaced, kept here as the reference (RefWavefront, ref_walk,
ref_plan: the code of shared/planning/wavefront.py and modes/default.py before issue 14).

Covered: start groups and single starts, graded goal groups, inhibited neurons, a small lambda
(F outvotes beta, so the walk's refractory fallback runs), spreading in slices (the closed
loop's max_new_waves) and the recorded trace."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reach.shared.config import PlanConf
from reach.shared.planning import GoalImage, PlanGraph, Scratch, StartImage, Wavefront, plan_default
from reach.shared.planning.competition import choose

from synth_maps import bundle_map, held_out_tasks

I64 = np.int64


def row_positions(indptr: np.ndarray, rows: np.ndarray) -> np.ndarray:
    starts = indptr[rows]
    lens = indptr[rows + 1] - starts
    cs = np.cumsum(lens)
    total = int(cs[-1]) if cs.size else 0
    if total == 0:
        return np.zeros(0, I64)
    return np.arange(total, dtype=I64) + np.repeat(starts - (cs - lens), lens)


def dedupe(idx: np.ndarray, stamp: np.ndarray) -> np.ndarray:
    k = np.arange(idx.size, dtype=np.int32)
    stamp[idx] = k
    return idx[stamp[idx] == k]


class RefWavefront:
    """The numpy wavefront: one sparse row gather on B.T per wave."""

    def __init__(self, g: PlanGraph, idx, seeds, max_waves: int, n: int, blocked=None):
        idx, seeds = np.asarray(idx, I64), np.asarray(seeds, I64)
        order = np.argsort(seeds, kind="stable")
        self.g, self.max_waves, self.blocked = g, int(max_waves), blocked
        self.wave, self.stamp = np.full(n, -1, np.int32), np.zeros(n, np.int32)
        self.seed_idx, self.seed_w, self.next_seed = idx[order], seeds[order], 0
        self.w, self.frontier, self.trace = -1, np.zeros(0, I64), []
        self.n_touched = 0

    @property
    def exhausted(self) -> bool:
        return self.frontier.size == 0 and self.next_seed >= self.seed_idx.size

    def advance(self) -> None:
        w, P = self.w + 1, self.g.P
        cand = P.indices[row_positions(P.indptr, self.frontier)]
        ns = self.next_seed
        if ns < self.seed_idx.size and self.seed_w[ns] <= w:
            j = int(np.searchsorted(self.seed_w, w, side="right"))
            cand = np.concatenate([cand, self.seed_idx[ns:j].astype(np.int32)])
            self.next_seed = j
        cand = cand[self.wave[cand] < 0]
        if self.blocked is not None:
            cand = cand[~self.blocked[cand]]
        if cand.size > 1:
            cand = dedupe(cand, self.stamp)
        self.wave[cand] = w
        self.frontier, self.w = cand, w
        self.n_touched += cand.size
        if cand.size:
            self.trace.append((w, cand.astype(I64)))

    def run_until_any(self, targets, max_new_waves=None) -> tuple[str, int]:
        targets, done = np.asarray(targets, I64), 0
        while True:
            act = self.wave[targets] >= 0
            if act.any():
                return "reached", int(targets[int(np.argmax(act))])
            if self.exhausted:
                return "no_path", -1
            if self.w >= self.max_waves:
                return "max_waves", -1
            if max_new_waves is not None and done >= max_new_waves:
                return "waiting", -1
            self.advance()
            done += 1

    def beta(self, idx):
        w = self.wave[idx]
        return np.where(w >= 0, 1.0 - w / (self.max_waves + 1.0), 0.0)


def ref_walk(g: PlanGraph, start: int, wf: RefWavefront, goal_set: set, lam: float, max_steps: int):
    indptr, indices, data, wave = g.B.indptr, g.B.indices, g.B.data, wf.wave
    lq = lam / (wf.max_waves + 1.0)
    path, seen = [int(start)], {int(start)}
    fired = np.zeros(g.n, bool)
    while True:
        r = path[-1]
        lo, hi = indptr[r], indptr[r + 1]
        n = -1
        if hi > lo:
            succ = indices[lo:hi]
            wv = wave[succ]
            chi = data[lo:hi] - lq * wv
            chi[wv < 0] = -np.inf
            k = int(chi.argmax())
            if wv[k] >= 0:
                n = int(succ[k])
        if n in seen:
            fired[np.asarray(path, I64)] = True
            n, _ = choose(g, r, wf.beta, fired, lam)
            fired[np.asarray(path, I64)] = False
        if r in goal_set and (n < 0 or wave[n] >= wave[r]):
            return path, "goal"
        if n < 0:
            return path, "stuck"
        if len(path) > max_steps:
            return path, "max_step"
        path.append(n)
        seen.add(n)


def ref_plan(g: PlanGraph, starts: np.ndarray, goal: GoalImage, conf: PlanConf) -> tuple:
    """plan_default's spreading and walk, on the numpy reference."""
    wf = RefWavefront(g, goal.neurons, goal.seed_waves, conf.max_waves, g.n, goal.inhibited)
    primary = starts[:max(1, int(conf.start_group))]
    status, r0 = wf.run_until_any(primary)
    if status == "no_path" and starts.size > primary.size:
        act = np.flatnonzero(wf.wave[starts] >= 0)
        if act.size:
            status, r0 = "reached", int(starts[act[0]])
    r0 = int(starts[0]) if r0 < 0 else r0
    if status != "reached":
        path, reason = [r0], status
    else:
        cap = max(int(conf.max_step), int(wf.wave[r0]) + 1)
        path, reason = ref_walk(g, r0, wf, set(goal.neurons.tolist()), conf.lam, cap)
    return path, reason, wf.w + 1, wf.n_touched


@pytest.fixture(scope="module")
def world():
    m = bundle_map(600, seed=11)
    S, G = held_out_tasks(m, 60, seed=12)
    return m, PlanGraph(m.B), S, G


def tasks(m, S, G, rng: np.random.Generator):
    """(start group, goal image) pairs: groups of the nearest connected neurons, graded seeds,
    every third task with 3 % of the neurons inhibited."""
    out = []
    for k, (s, q) in enumerate(zip(S, G)):
        cs = m.centres[np.flatnonzero(m.connected == s)[0]] / m.res
        cq = m.centres[np.flatnonzero(m.connected == q)[0]] / m.res
        _, js = m.tree.query(cs, k=1 + k % 20)
        _, jq = m.tree.query(cq, k=1 + (3 * k) % 40)
        starts = m.connected[np.atleast_1d(js)].astype(I64)
        goal_n = m.connected[np.atleast_1d(jq)].astype(I64)
        seeds = np.arange(goal_n.size, dtype=I64) // 2
        blocked = None
        if k % 3 == 2:
            blocked = rng.uniform(size=m.n) < 0.03
            blocked[starts[:1]] = blocked[goal_n[:1]] = False
        out.append((starts, GoalImage(neurons=goal_n, seed_waves=seeds, inhibited=blocked)))
    return out


@pytest.mark.parametrize("lam", [1e3, 0.2])
def test_compiled_plans_equal_the_numpy_reference(world, lam):
    m, g, S, G = world
    conf = dataclasses.replace(PlanConf(), lam=lam)
    scratch = Scratch(g.n)
    reasons: dict[str, int] = {}
    for starts, goal in tasks(m, S, G, np.random.default_rng(5)):
        want = ref_plan(g, starts, goal, conf)
        r = plan_default(g, StartImage(neurons=starts), goal, conf, scratch)
        assert (r.neurons.tolist(), r.reason, r.waves, r.touched) == (list(want[0]), *want[1:])
        reasons[r.reason] = reasons.get(r.reason, 0) + 1
    assert scratch.clean
    assert reasons.get("goal", 0) > 20, reasons  # most plans move, so the walks are compared
    if lam < 1:
        assert len(reasons) >= 2, reasons  # F outvotes beta: some walks stop short of the goal


@pytest.mark.parametrize("compact", [True, False])
def test_sliced_spreading_and_trace_equal_the_reference(world, compact):
    """On the compact map (the default) and on the whole map the waves and each wave's neurons are
    the reference's; the two maps give the same arrival order."""
    m, g, S, G = world
    assert g.nc < g.n  # the synthetic map has neurons without a synapse, as a learned one does
    everyone = np.arange(g.n)
    for s, q in list(zip(S, G))[:10]:
        ref = RefWavefront(g, [q], [0], 400, g.n)
        wf = Wavefront(g, np.array([q]), np.array([0]), 400, Scratch(g.n), record=True, compact=compact)
        assert wf.compact == compact
        while True:  # the closed loop's slices: 3 waves per call
            st_ref = ref.run_until_any(np.array([s]), 3)
            st = wf.run_until_any(np.array([s]), 3)
            assert st == st_ref and wf.w == ref.w and (wf.wave_of(everyone) == ref.wave).all()
            if st[0] != "waiting":
                break
        assert [(w, sorted(n.tolist())) for w, n, _ in wf.trace] == \
            [(w, sorted(n.tolist())) for w, n in ref.trace]
        if compact:  # each row keeps its synapses' order: the arrival order is the whole map's
            whole = Wavefront(g, np.array([q]), np.array([0]), 400, Scratch(g.n), record=True, compact=False)
            assert whole.run_until_any(np.array([s])) == st
            assert [(w, n.tolist(), b.tolist()) for w, n, b in whole.trace] == \
                [(w, n.tolist(), b.tolist()) for w, n, b in wf.trace]
            whole.reset()
        wf.reset()
        assert (wf.wave == -1).all()


def test_compact_and_whole_map_plan_the_same_with_and_without_lonely_goal_neurons(world):
    """plan_default and plan_weighted on the compact map (PlanGraph's default) and on the whole map
    (PlanGraph(B, compact=False): the code before the compact map): the same paths, reasons, waves
    and touched counts, also for goal groups with a neuron without synapses (which fall back to the
    whole map) and with inhibited neurons."""
    from reach.shared.planning import plan_weighted
    m, g, S, G = world
    whole = PlanGraph(m.B, compact=False)
    assert not whole.compact and whole.cP is whole.P
    lonely = np.setdiff1d(np.arange(g.n), g.nodes)[:3]
    rng = np.random.default_rng(5)
    blocked = rng.random(g.n) < 0.02
    conf = dataclasses.replace(PlanConf(), facility=1.0)
    scratch = Scratch(g.n)
    moved = 0
    for k, (s, q) in enumerate(list(zip(S, G))[:20]):
        idx = np.array([q]) if k % 3 else np.concatenate([[q], lonely])
        goal = GoalImage.seeded(idx, np.arange(idx.size), inhibited=blocked if k % 4 == 1 else None)
        for plan in (plan_default, plan_weighted):
            a = plan(g, StartImage.of([s]), goal, conf, scratch, record=True)
            b = plan(whole, StartImage.of([s]), goal, conf, scratch, record=True)
            assert (a.neurons.tolist(), a.reason, a.waves, a.touched) == (b.neurons.tolist(), b.reason, b.waves,
                                                                          b.touched), (k, plan.__name__)
            assert [(w, n.tolist()) for w, n, _ in a.beta_trace] == [(w, n.tolist()) for w, n, _ in b.beta_trace]
            moved += a.steps > 0
    assert moved >= 10 and scratch.clean


def test_locality_order_renumbers_the_compact_map_and_changes_no_plan(world):
    """PlanGraph's compact map puts its nodes in reverse Cuthill-McKee order (the synthetic map
    scatters its connected neurons over the index space at random): the same nodes, synapses
    nearer in memory (a smaller median index gap between the two ends), each row's synapses in
    B's order, and the same plans as in index order (PlanGraph(B, locality=False))."""
    from reach.shared.planning import plan_weighted
    m, g, S, G = world
    plain = PlanGraph(m.B, locality=False)
    assert g.locality and not plain.locality
    assert (np.sort(g.nodes) == plain.nodes).all() and (g.nodes != plain.nodes).any()

    def gap(gr: PlanGraph) -> float:
        rows = np.repeat(np.arange(gr.nc), np.diff(gr.cP.indptr))
        return float(np.median(np.abs(rows - gr.cP.indices)))

    assert gap(g) < 0.2 * gap(plain), (gap(g), gap(plain))
    for r in g.nodes[:50]:  # row r of the compact B is B's row r, relabelled, in B's order
        lo, hi = g.cB.indptr[g.local[r]], g.cB.indptr[g.local[r] + 1]
        np.testing.assert_array_equal(g.nodes[g.cB.indices[lo:hi]], g.successors(int(r))[0])
    conf = dataclasses.replace(PlanConf(), facility=1.0)
    scratch = Scratch(g.n)
    for s, q in list(zip(S, G))[:20]:
        goal = GoalImage.seeded(np.array([q]), np.array([0]))
        for plan in (plan_default, plan_weighted):
            a = plan(g, StartImage.of([s]), goal, conf, scratch, record=True)
            b = plan(plain, StartImage.of([s]), goal, conf, scratch, record=True)
            assert (a.neurons.tolist(), a.reason, a.waves, a.touched) == (b.neurons.tolist(), b.reason, b.waves,
                                                                          b.touched)
            assert [(w, n.tolist()) for w, n, _ in a.beta_trace] == [(w, n.tolist()) for w, n, _ in b.beta_trace]
    assert scratch.clean


def test_a_goal_neuron_without_synapses_spreads_on_the_whole_map(world):
    """A goal group with a neuron that has no synapse cannot live on the compact map: the
    wavefront runs on the whole map then, with the same answer for the neurons it shares."""
    m, g, S, G = world
    lonely = int(np.setdiff1d(np.arange(g.n), g.nodes)[0])
    wf = Wavefront(g, np.array([G[0], lonely]), np.array([0, 5]), 400, Scratch(g.n))
    assert not wf.compact
    assert wf.run_until(lonely) == "reached" and wf.wave_of(lonely) == 5
    wf.reset()


def test_indices_are_checked_before_the_kernel_runs(world):
    """The compiled kernels do not check bounds: the wavefront refuses what would read outside."""
    m, g, S, G = world
    wf = Wavefront(g, np.array([G[0]]), np.array([0]), 400, Scratch(g.n))
    with pytest.raises(ValueError, match="out of range"):
        wf.run_until(g.n)
    with pytest.raises(ValueError, match="out of range"):
        wf.run_until_any(np.array([S[0], -1]))
    with pytest.raises(ValueError, match="blocked"):
        Wavefront(g, np.array([G[0]]), np.array([0]), 400, Scratch(g.n), blocked=np.zeros(g.n - 1, bool))


def test_a_mask_is_gathered_onto_the_compact_map_once_per_mask():
    """Numbering.mask: on the compact map the (N,) mask read on its nodes, computed once per
    read-only mask object and anew for a writable one; on the whole map the mask itself; none: an
    empty array."""
    import scipy.sparse as sp
    from reach.shared.planning.graph import PlanGraph
    B = sp.csr_matrix((np.ones(3, np.float32), ([0, 2, 5], [2, 5, 7])), shape=(9, 9))
    g = PlanGraph(B)
    num = g.numbering(np.array([7]))
    blocked = np.zeros(9, bool)
    blocked[[1, 5]] = True
    got = num.mask(blocked)  # writable: its caller may change it, so it is gathered each time
    np.testing.assert_array_equal(got, blocked[g.nodes])
    blocked[2] = True
    np.testing.assert_array_equal(num.mask(blocked), blocked[g.nodes])
    frozen = blocked.copy()
    frozen.flags.writeable = False  # as ReachPlanner caches its masks: gathered once, kept
    kept = num.mask(frozen)
    np.testing.assert_array_equal(kept, frozen[g.nodes])
    assert num.mask(frozen) is kept
    assert num.mask(None).size == 0
    whole = PlanGraph(B, compact=False).numbering(np.array([7]))
    np.testing.assert_array_equal(whole.mask(blocked), blocked)


@pytest.mark.parametrize("seed", range(3))
def test_the_counting_sort_of_seed_waves_is_numpys_stable_argsort(seed):
    from reach.shared.planning.wavefront import seed_order
    rng = np.random.default_rng(seed)
    for k, top in ((10, 3), (5000, 48), (20000, 400), (300, 10 ** 7)):  # the last: numpy's own sort
        seeds = rng.integers(0, top + 1, size=k).astype(np.int64)
        np.testing.assert_array_equal(seed_order(seeds), np.argsort(seeds, kind="stable"))
