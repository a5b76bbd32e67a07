"""Planning and execution (paper V-D: eq. 3, Alg. 2; III-B's four properties) on the bundle map B.

Pure functions on a ``scipy.sparse`` CSR matrix ``B`` (N x N, float32, post x pre; see
shared/learning/model.py): ``B[i, j] > 0`` means neuron j fired right after neuron i, so the successors n
of r are the non-zeros of row r of B (``F[r, n] = B[r, n]``, ``F = B.T``) and ``B @ beta`` carries
activity from later neurons back to earlier ones (backward spreading from the goal). Nothing here
knows how B was learned, nor does any I/O.

Two planners:

``plan_faithful``  Alg. 2 as written: beta = 0; every planning step runs K = ``spread_per_step``
    explicit Euler updates of eq. 3 (the pseudocode updates beta inside a loop over the neurons,
    i.e. it does not say how many whole-map updates happen per step; K = 1, one synchronous
    update per step, is the default), then the successors n of r with beta_n > 0 that are not
    refractory compete with chi_n = lambda beta_n + F[r, n]; the argmax fires and turns
    refractory. It keeps the paper's failure modes (DESIGN section 7): the explicit step is
    unstable where eta_B (B beta + gamma) > 2 (hubs), beta saturates, the first move comes late.
    K's effect: beta reaches h hops from the goal after h + 1 updates, so the first move comes at
    step ceil(hops / K) - 1 (a chain of 50: step 48 with K = 1, and the 49 moves no longer fit in
    80 steps; 24 with K = 2, 9 with K = 5), while a larger K drives the hubs over the stability
    limit sooner (978k-neuron synthetic map: diverged in 6/20 plans at K = 1, 15/20 at K = 5,
    20/20 at K = 20). ``scheme="semi_implicit"`` swaps in a stable step with the same fixed point
    (no divergence, still at most half the goals reached).

``plan_default``   what works (measurements in the docstring and in benchmarks/bench_plan.py):
    spreading activation as a wavefront from the goal group backwards through B. A neuron's
    activation encodes its ARRIVAL ORDER (a latency code, beta_i = 1 - wave_i / (max_waves + 1)),
    so beta keeps a gradient everywhere instead of saturating; spreading stops as soon as the
    wavefront reaches the start (property 1: no motion before that); the walk is Alg. 2's
    competition chi = lambda beta + F[r, n] on that beta, and it ends at a goal neuron that has no
    successor of higher beta (a local source of the goal group).

``ClosedLoop`` runs the default mode one step at a time on the sensed current neuron, for the
paper's properties 3 (the goal changes or disappears) and 4 (perturbations).

Performance: every plan touches only the part of the map the spreading reaches. Prepare the
map once with ``PlanGraph(B)`` (it holds B and its transpose for the predecessor look-ups, about
the cost of one ``B.T.tocsr()``) and pass the graph instead of B when planning repeatedly;
passing a bare matrix prepares one per call (42 ms at 1e6 neurons, 1.3 s at 8.6e6). A PlanGraph
shares B's arrays: build a new one when B changes (online learning). It keeps scratch arrays:
use one per thread.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp

from reach.shared.config import PlanConf

# Why a plan ended (PlanResult.reason).
REASONS = ("goal", "max_step", "stuck", "no_path", "diverged", "max_waves")

_I64 = np.int64
_EMPTY = np.zeros(0, _I64)


# --------------------------------------------------------------------------------------------
# Results and the prepared map
# --------------------------------------------------------------------------------------------


@dataclass
class PlanResult:
    """One plan.

    neurons: (L,) int64, the fired neurons, start first (L - 1 moves).
    steps: planning steps run (faithful: Alg. 2's ``step``; default: moves of the walk).
    first_move_step: the step at which the first neuron fired (-1: never). Faithful: Alg. 2's
        step counter; default: 0 (the walk starts once spreading has reached the start).
    first_move_update: spreading updates run before the first move (faithful: K per step, eq. 3
        updates; default: wavefronts), the same unit for both modes (-1: never).
    reason: one of REASONS ("goal" iff reached; "max_waves": default mode ran out of waves).
    waves: spreading updates run in all (faithful: eq. 3 updates; default: wavefronts).
    touched: neurons in the state vector (faithful: those within K * max_step hops of the goal;
        default: those the wavefront activated).
    beta_trace: when recorded, (step, idx (k,) int64, beta (k,) float64) per step (faithful: the
        non-zero beta after each step's updates; default: the neurons activated by each wave).
    timing: seconds, {"setup", "spread", "walk", "total"}.
    """

    reached: bool
    neurons: np.ndarray
    steps: int
    first_move_step: int
    first_move_update: int
    reason: str
    mode: str
    waves: int = 0
    touched: int = 0
    beta_trace: list[tuple[int, np.ndarray, np.ndarray]] = field(default_factory=list)
    timing: dict[str, float] = field(default_factory=dict)


class PlanGraph:
    """B prepared for planning.

    B: (N, N) CSR, row r = successors of r with weights F[r, n] = B[r, n].
    P: (N, N) CSR of B.T, row j = predecessors i of j (B[i, j] > 0): the wavefront's look-up.
    Scratch arrays (reset after every use) make a plan cost O(touched part), not O(N).
    """

    def __init__(self, B: sp.spmatrix | sp.sparray) -> None:
        B = sp.csr_matrix(B)
        if B.shape[0] != B.shape[1]:
            raise ValueError(f"B must be square, got {B.shape}")
        if B.nnz and (B.data <= 0).any():  # a stored zero is no synapse (successors are > 0)
            B = B.copy()
            B.data[B.data < 0] = 0
            B.eliminate_zeros()
        if not B.has_sorted_indices:
            B = B.sorted_indices()
        self.B = B
        self.P = B.T.tocsr()
        self.p_ends = self.P.indptr[1:]  # view: row ends, saves a temporary per wave
        self.b_ends = B.indptr[1:]
        self.n = int(B.shape[0])
        self.max_weight = float(B.data.max()) if B.nnz else 0.0
        self._wave = np.full(self.n, -1, np.int32)  # scratch: wave of each neuron, -1 inactive
        self._fired = np.zeros(self.n, bool)  # scratch: refractory neurons of one plan
        self._stamp = np.zeros(self.n, np.int32)  # scratch: de-duplication without sorting

    def successors(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """(n (k,) int32, F[r, n] (k,) float32): the successors of neuron r (row r of B)."""
        lo, hi = self.B.indptr[r], self.B.indptr[r + 1]
        return self.B.indices[lo:hi], self.B.data[lo:hi]


def as_graph(B: PlanGraph | sp.spmatrix | sp.sparray) -> PlanGraph:
    """B itself if it is already a PlanGraph, else a new one."""
    return B if isinstance(B, PlanGraph) else PlanGraph(B)


# --------------------------------------------------------------------------------------------
# Eq. 3
# --------------------------------------------------------------------------------------------


def spread_step(B: sp.spmatrix, beta: np.ndarray, gamma: np.ndarray, eta_B: float, tau_B: float) -> np.ndarray:
    """One explicit Euler step of eq. 3: beta + eta_B (B beta + gamma)(1 - beta) - beta / tau_B.

    B: (N, N) sparse; beta, gamma: (N,) dense. Returns a new (N,) array. Unstable where
    eta_B (B beta + gamma) > 2 (the linearisation's factor 1 - eta_B u - 1/tau_B leaves (-1, 1)).
    """
    drive = B @ beta + gamma  # eq. 3: B beta + gamma
    return beta + eta_B * drive * (1.0 - beta) - beta / tau_B


def spread_step_semi_implicit(B: sp.spmatrix, beta: np.ndarray, gamma: np.ndarray, eta_B: float,
                              tau_B: float) -> np.ndarray:
    """Eq. 3 with the loss terms taken at the new time (linearly implicit, same fixed point).

    beta' = beta + eta_B u (1 - beta') - beta' / tau_B with u = B beta + gamma, i.e.
    beta' = (beta + eta_B u) / (1 + eta_B u + 1 / tau_B): stays in [0, 1) for any eta_B, u >= 0.
    """
    drive = eta_B * (B @ beta + gamma)
    return (beta + drive) / (1.0 + drive + 1.0 / tau_B)


SCHEMES: dict[str, Callable[..., np.ndarray]] = {
    "explicit": spread_step,
    "semi_implicit": spread_step_semi_implicit,
}


# --------------------------------------------------------------------------------------------
# Sparse helpers (no Python loop over neurons or synapses)
# --------------------------------------------------------------------------------------------


def _row_positions(indptr: np.ndarray, rows: np.ndarray, ends: np.ndarray | None = None) -> np.ndarray:
    """(sum of row lengths,) positions into indices/data of the rows ``rows``, concatenated.

    indptr: (N + 1,) CSR pointers; ends: optionally indptr[1:] (saves the rows + 1 temporary).
    """
    starts = indptr[rows]
    lens = (indptr[1:] if ends is None else ends)[rows] - starts
    cs = np.cumsum(lens)
    total = int(cs[-1]) if cs.size else 0
    if total == 0:
        return _EMPTY
    # position = arange + (row start - where the row begins in the output)
    return np.arange(total, dtype=_I64) + np.repeat(starts - (cs - lens), lens)


def _dedupe(idx: np.ndarray, stamp: np.ndarray) -> np.ndarray:
    """idx with duplicates removed (the last occurrence kept), O(len) with a scratch array."""
    k = np.arange(idx.size, dtype=np.int32)
    stamp[idx] = k  # the last write wins for a repeated neuron
    return idx[stamp[idx] == k]


def _submatrix(B: sp.csr_matrix, R: np.ndarray) -> sp.csr_matrix:
    """B[R][:, R] for sorted unique R (m,), as an (m, m) float64 CSR, in O(nnz of the rows R)."""
    pos = _row_positions(B.indptr, R)
    cols = B.indices[pos]
    lens = B.indptr[R + 1] - B.indptr[R]
    rowid = np.repeat(np.arange(R.size), lens)
    loc = np.searchsorted(R, cols)
    np.minimum(loc, R.size - 1, out=loc)
    keep = R[loc] == cols
    indptr = np.zeros(R.size + 1, _I64)
    np.cumsum(np.bincount(rowid[keep], minlength=R.size), out=indptr[1:])
    return sp.csr_matrix((B.data[pos[keep]].astype(np.float64), loc[keep], indptr), shape=(R.size, R.size))


def _as_idx(x: int | Sequence[int] | np.ndarray) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=_I64)).ravel()


# --------------------------------------------------------------------------------------------
# The wavefront (default mode's spreading activation)
# --------------------------------------------------------------------------------------------


class Wavefront:
    """Spreading activation from a goal group backwards through B, one wave per update.

    Wave w activates (a) the predecessors of wave w - 1's neurons (i with B[i, frontier] > 0) that
    are not yet active and (b) the goal neurons whose seed wave is w. A neuron's wave is thus
    min over goal neurons g of (seed_g + hops from it to g along synapses). Latency code:
    beta_i = 1 - wave_i / (max_waves + 1) in (0, 1], 0 where inactive.

    wave: (N,) int32 buffer, -1 = inactive, owned by the caller (reset() restores it to -1).
    """

    def __init__(self, g: PlanGraph, idx: np.ndarray, seeds: np.ndarray, max_waves: int,
                 wave: np.ndarray, record: bool = False) -> None:
        idx, seeds = _as_idx(idx), _as_idx(seeds)
        if idx.size != seeds.size:
            raise ValueError(f"goal idx ({idx.size}) and seed waves ({seeds.size}) differ in length")
        if idx.size == 0:
            raise ValueError("empty goal group")
        if (idx < 0).any() or (idx >= g.n).any():
            raise ValueError("goal neuron index out of range")
        if (seeds < 0).any():
            raise ValueError("seed waves must be >= 0")
        order = np.argsort(seeds, kind="stable")
        self.g, self.max_waves, self.wave, self.record = g, int(max_waves), wave, record
        self._seed_idx, self._seed_w, self._next_seed = idx[order], seeds[order], 0
        self._seed_list, self._seed_n = self._seed_w.tolist(), int(idx.size)
        self.w = -1  # the last wave computed
        self.frontier = _EMPTY
        self.touched: list[np.ndarray] = []
        self.n_touched = 0
        self.trace: list[tuple[int, np.ndarray, np.ndarray]] = []

    @property
    def exhausted(self) -> bool:
        """No wave can activate anything more."""
        return self.frontier.size == 0 and self._next_seed >= self._seed_idx.size

    def advance(self) -> np.ndarray:
        """Compute wave w + 1; return its new neurons (k,) int32."""
        w = self.w + 1
        g = self.g
        f = self.frontier
        P = g.P
        if f.size == 1:  # chains: a slice, no gather
            r = int(f[0])
            cand = P.indices[P.indptr[r]:P.indptr[r + 1]]
        else:
            cand = P.indices[_row_positions(P.indptr, f, g.p_ends)]  # predecessors i: B[i, f] > 0
        ns = self._next_seed
        if ns < self._seed_n and self._seed_list[ns] <= w:  # goal neurons seeded at this wave
            j = int(np.searchsorted(self._seed_w, w, side="right"))
            cand = np.concatenate([cand, self._seed_idx[ns:j].astype(np.int32)])
            self._next_seed = j
        cand = cand[self.wave[cand] < 0]
        if cand.size > 1:
            cand = _dedupe(cand, g._stamp)
        self.wave[cand] = w
        self.frontier, self.w = cand, w
        if cand.size:
            self.touched.append(cand)
            self.n_touched += cand.size
            if self.record:
                self.trace.append((w, cand.astype(_I64), self.beta(cand)))
        return cand

    def run_until(self, target: int, max_new_waves: int | None = None) -> str:
        """Spread until ``target`` is active: "reached", "no_path", "max_waves" or "waiting"
        (when ``max_new_waves`` waves ran without reaching it)."""
        done = 0
        while self.wave[target] < 0:
            if self.exhausted:
                return "no_path"
            if self.w >= self.max_waves:
                return "max_waves"
            if max_new_waves is not None and done >= max_new_waves:
                return "waiting"
            self.advance()
            done += 1
        return "reached"

    def run_until_any(self, targets: np.ndarray, max_new_waves: int | None = None) -> tuple[str, int]:
        """Spread until any of ``targets`` (k,) is active; returns (status, the first of them, in
        the given order, that is active, or -1)."""
        targets = _as_idx(targets)
        done = 0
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

    def run_all(self, max_hops: int) -> np.ndarray:
        """Spread until exhausted or wave ``max_hops``; return the active neurons, sorted (m,)."""
        while not self.exhausted and self.w < max_hops:
            self.advance()
        return np.sort(np.concatenate(self.touched)) if self.touched else _EMPTY

    def beta(self, idx: np.ndarray) -> np.ndarray:
        """Latency-coded beta of neurons idx (k,): 1 - wave / (max_waves + 1), 0 if inactive."""
        w = self.wave[idx]
        return np.where(w >= 0, 1.0 - w / (self.max_waves + 1.0), 0.0)

    def reset(self) -> None:
        """Restore the wave buffer to all -1 (O(touched))."""
        if self.touched:
            self.wave[np.concatenate(self.touched)] = -1
        self.touched, self.frontier, self.n_touched = [], _EMPTY, 0


# --------------------------------------------------------------------------------------------
# Alg. 2's competition
# --------------------------------------------------------------------------------------------


def _choose(g: PlanGraph, r: int, beta_of: Callable[[np.ndarray], np.ndarray], fired: np.ndarray,
            lam: float, theta: float = 0.0) -> tuple[int, float]:
    """Alg. 2's competition in map C for the current neuron r.

    Candidates: successors n of r (F[r, n] = B[r, n] > 0) with beta_n > theta that are not
    refractory (fired[n]); chi_n = lambda beta_n + F[r, n]; returns (argmax n, its beta), or
    (-1, 0.0) when there is no candidate (max chi = 0 in Alg. 2's terms).
    """
    n, f = g.successors(r)
    if n.size == 0:
        return -1, 0.0
    b = beta_of(n)
    ok = (b > theta) & ~fired[n]
    if not ok.any():
        return -1, 0.0
    n, f, b = n[ok], f[ok], b[ok]
    k = int(np.argmax(lam * b + f))  # chi = lambda beta + F[r, n]; ties: the lowest index
    return int(n[k]), float(b[k])


def _path_exists(g: PlanGraph, start: int, goal: np.ndarray) -> bool:
    """Whether some directed path along synapses leads from start into the goal set."""
    wf = Wavefront(g, goal, np.zeros(goal.size, _I64), g.n, g._wave)
    try:
        return wf.run_until(start) == "reached"
    finally:
        wf.reset()


# --------------------------------------------------------------------------------------------
# Faithful mode: Alg. 2 literally
# --------------------------------------------------------------------------------------------


def plan_faithful(B: PlanGraph | sp.spmatrix, start: int, gamma: tuple[np.ndarray, np.ndarray],
                  goal: Sequence[int] | np.ndarray | set[int], conf: PlanConf, record: bool = False,
                  scheme: str = "explicit") -> PlanResult:
    """Alg. 2 as written (paper V-D), with eq. 3 integrated by ``scheme`` ("explicit" = literal).

    B: (N, N) CSR post x pre, or a PlanGraph. start: neuron index. gamma: (idx (k,), values (k,))
    the goal activity (image of completion). goal: the goal neuron indices (Alg. 2's
    ``r != goal``). conf: eta_B, tau_B, lam, max_step, spread_per_step (K eq. 3 updates per step).

    Exact restriction: after t updates beta is non-zero only within t - 1 hops (backwards along
    B) of a neuron with gamma > 0, so the state vector holds only the neurons within
    K * max_step hops of the goal and the matvecs run on that sub-matrix; the result is the same
    as on the whole map. beta is float64 (float32 underflows to 0 beyond ~40 hops at eta_B = 0.1,
    and Alg. 2's test is beta > 0).

    Departures from a bare transcription, none of which changes a path: the loop ends early
    when r can never move again ("stuck": no successor that is not refractory and within reach of
    the spreading), and when beta turns non-finite ("diverged": the explicit step blows up; guarded
    with np.errstate, not fixed). A failed plan is "no_path" when no directed path leads from
    start to the goal at all.
    """
    t0 = time.perf_counter()
    g = as_graph(B)
    step_fn = SCHEMES[scheme]
    K, max_step = int(conf.spread_per_step), int(conf.max_step)
    if K < 1:
        raise ValueError("spread_per_step must be >= 1")
    if not 0 <= int(start) < g.n:
        raise ValueError(f"start neuron {start} out of range 0..{g.n - 1}")
    gi, gv = _as_idx(gamma[0]), np.asarray(gamma[1], np.float64).ravel()
    if gi.size != gv.size or gi.size == 0:
        raise ValueError("gamma needs as many values as goal neurons, at least one")
    goal_arr = np.unique(_as_idx(list(goal) if isinstance(goal, (set, frozenset)) else goal))
    goal_set = set(goal_arr.tolist())
    src = gi[gv > 0]
    # The neurons whose beta can become non-zero within K * max_step updates (exact, see above).
    wf = Wavefront(g, src, np.zeros(src.size, _I64), K * max_step, g._wave) if src.size else None
    try:
        R = wf.run_all(K * max_step) if wf is not None else _EMPTY
    finally:
        if wf is not None:
            wf.reset()
    Bs = _submatrix(g.B, R)
    gam = np.zeros(R.size)
    np.add.at(gam, np.searchsorted(R, gi[gv > 0]), gv[gv > 0])
    beta = np.zeros(R.size)  # Alg. 2: beta <- 0 for all neurons

    def local(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions of neurons n in R and whether they are in R."""
        if R.size == 0:
            return np.zeros(n.size, _I64), np.zeros(n.size, bool)
        p = np.minimum(np.searchsorted(R, n), R.size - 1)
        return p, R[p] == n

    def beta_of(n: np.ndarray) -> np.ndarray:
        p, inside = local(n)
        return np.where(inside, beta[p], 0.0)

    t1 = time.perf_counter()
    r, path, fired = int(start), [int(start)], g._fired
    fired[r] = True  # Alg. 2: fired_neurons <- {r}
    steps, first, reason, updates = 0, -1, "", 0
    trace: list[tuple[int, np.ndarray, np.ndarray]] = []
    t_spread = 0.0
    try:
        with np.errstate(all="ignore"):
            while r not in goal_set and steps < max_step:
                ts = time.perf_counter()
                for _ in range(K):  # K eq. 3 updates per planning step
                    beta = step_fn(Bs, beta, gam, conf.eta_B, conf.tau_B)
                updates += K
                t_spread += time.perf_counter() - ts
                if record:
                    nz = np.flatnonzero(beta)
                    trace.append((steps, R[nz], beta[nz].copy()))
                if not np.isfinite(beta).all():
                    reason = "diverged"
                    break
                n, _ = _choose(g, r, beta_of, fired, conf.lam)
                if n >= 0:  # max chi > 0: the winner fires and turns refractory
                    r = n
                    path.append(r)
                    fired[r] = True
                    if first < 0:
                        first = steps
                else:
                    succ, _ = g.successors(r)
                    _, inside = local(succ.astype(_I64))
                    if not (inside & ~fired[succ]).any():
                        reason = "stuck"  # r can never move again
                        break
                steps += 1
    finally:
        fired[np.asarray(path, _I64)] = False
    reached = r in goal_set
    if reached:
        reason = "goal"
    else:
        reason = reason or "max_step"
        if reason != "diverged" and not _path_exists(g, int(start), goal_arr):
            reason = "no_path"
    t2 = time.perf_counter()
    return PlanResult(reached=reached, neurons=np.asarray(path, _I64), steps=steps,
                      first_move_step=first, first_move_update=K * (first + 1) if first >= 0 else -1,
                      reason=reason, mode=f"faithful/{scheme}", waves=updates, touched=int(R.size),
                      beta_trace=trace,
                      timing=dict(setup=t1 - t0, spread=t_spread, walk=t2 - t1 - t_spread, total=t2 - t0))


# --------------------------------------------------------------------------------------------
# Default mode: latency-coded wavefront, then the walk
# --------------------------------------------------------------------------------------------


def _walk(g: PlanGraph, start: int, wf: Wavefront, goal_set: set[int], lam: float,
          max_steps: int) -> tuple[list[int], str]:
    """Alg. 2's competition from start on the wavefront's latency code, until a local source.

    Per step: chi_n = lambda beta_n + F[r, n] over the active successors n of r, written on the
    waves (beta_n = 1 - wave_n q, q = 1 / (max_waves + 1)) as F[r, n] - lambda q wave_n + lambda,
    argmax. Refractoriness cannot bind on a static latency code (beta rises strictly along the
    walk, so no neuron comes twice); should the winner have fired already, that step is run by the
    general competition (_choose) with the refractory set. Stops at a goal neuron with no
    successor of higher beta ("goal"), at a neuron with no candidate ("stuck"), or after max_steps
    moves ("max_step"). Returns (path, reason).
    """
    indptr, indices, data, wave = g.B.indptr, g.B.indices, g.B.data, wf.wave
    lq = lam / (wf.max_waves + 1.0)
    path, seen = [int(start)], {int(start)}
    while True:
        r = path[-1]
        lo, hi = indptr[r], indptr[r + 1]
        n = -1
        if hi > lo:
            succ = indices[lo:hi]
            wv = wave[succ]
            chi = data[lo:hi] - lq * wv  # chi - lambda
            chi[wv < 0] = -np.inf  # beta = 0: no candidate
            k = int(chi.argmax())
            if wv[k] >= 0:
                n = int(succ[k])
        if n in seen:  # cannot happen on a static latency code; kept for safety
            fired = g._fired
            fired[np.asarray(path, _I64)] = True
            try:
                n, _ = _choose(g, r, wf.beta, fired, lam)
            finally:
                fired[np.asarray(path, _I64)] = False
        if r in goal_set and (n < 0 or wave[n] >= wave[r]):  # no successor of higher beta
            return path, "goal"
        if n < 0:
            return path, "stuck"
        if len(path) > max_steps:
            return path, "max_step"
        path.append(n)
        seen.add(n)


def plan_default(B: PlanGraph | sp.spmatrix, start: int | np.ndarray, goal_seeds: tuple[np.ndarray, np.ndarray],
                 conf: PlanConf, record: bool = False) -> PlanResult:
    """Default planner: latency-coded wavefront spreading, then Alg. 2's competition.

    B: (N, N) CSR post x pre, or a PlanGraph. start: neuron index, or a start GROUP (k,) of
    candidate neurons in order of preference (nearest the sensed state first): spreading stops
    at the first wave that reaches any of them, and the most preferred active one is the start
    (the paper's discussion: states as groups of neurons; measured on E6's held-out starts, the
    single nearest neuron is often a babbled trajectory's END, a sink with no way out: 0 of 40
    reached, see README). goal_seeds: (idx (k,),
    seed_waves (k,) int), the goal group and the wave at which each of its neurons starts firing
    (0 for a single goal neuron; shared.goals.target_goal grades it by distance to the target).
    conf: lam, max_waves.

    Spreading (replaces eq. 3, see the measurements below): wave w activates the not-yet-active
    predecessors of wave w - 1 (sparse row gathers on B.T, no loop over neurons) and the goal
    neurons seeded at w; beta_i = 1 - wave_i / (max_waves + 1). It stops as soon as the start is
    active (property 1: movement begins only then), or with "no_path" when the wavefront dies
    out, or "max_waves".

    Walk: from r, candidates are the successors with beta > 0 that are not refractory,
    chi = lambda beta + F[r, n], the argmax fires. Every non-goal active neuron has a successor
    one wave earlier (the one that activated it), so beta rises by 1 / (max_waves + 1) per move,
    and with lambda / (max_waves + 1) > max F (1e3 / 401 = 2.5 > 1 with the paper's lambda) the
    gradient decides and F only breaks ties between equally near successors (it prefers the
    bundle's centre): the walk takes exactly wave(start) - wave(end) moves, never revisits a neuron
    and never gets stuck. The step cap is max(conf.max_step, wave(start) + 1), so the paper's 80
    steps never cut a path short (the path length is known from the wave count; 43 % of the plans
    on the 3e5 synthetic map need more than 80 moves). The path is thus a shortest one in synapse
    hops (property 2). It ends at a goal neuron with no successor of higher beta: where the graded
    image of completion is nearest its centre along the bundles (a goal neuron whose seed wave is
    earlier than the wave from the centre would reach it counts as arrival).

    Measured (benchmarks/bench_plan.py; synthetic bundle maps shaped like DESIGN section 7's: 8 shared
    starts, 40-80-sample minimum-jerk babbling with a mid-course excursion, medRes grid, phi = 3,
    lnr, 25 % of neurons connected, 0.8 synapses per neuron; held-out goals, paper parameters;
    a 2-core machine shared with other jobs). 978k neurons, hubs with summed weights up to 484:
      default            200/200 reached (all had a path), 33 moves median (max 100),
                         4.3 ms median, 13 ms p99 (one bare B @ x over the map: 5.4 ms)
      faithful explicit  K = 1: 8/20 reached (6 diverged, 4 max_step, 2 stuck), first move at
                         step 25 (median), 140 ms; K = 5: 5/20 (15 diverged); K = 20: 0/20
                         (all diverged)
      semi-implicit      K = 1: 10/20 (no divergence; 9 max_step); K = 5: 8/20; K = 20: 6/20
    295k neurons: default 196/200 (the other 4 have no path), 43 % of them need more than 80
    moves, 5.0 ms median, 12 ms p99; faithful K = 1: 6/20 (7 stuck, 7 max_step).
    Each change answers one of those failures: the latency code cannot diverge or saturate
    (explicit eq. 3 diverged in 6-20 of 20 plans; the stable semi-implicit step still reaches
    at most half: beta saturates and the walker wanders until max_step); spreading stops at the
    start and the walk is not capped at 80 (faithful's first move at step 25-54 of 80); the goal
    group's local source ends the walk (the walker passing its goal, DESIGN 7 (d), was rare
    here: 0-1 of 20 failures). Semi-implicit beats explicit (no divergence) but the wavefront
    beats both. Cost: latency / (waves x one sparse update over the touched part) = 1.8 median.
    """
    t0 = time.perf_counter()
    g = as_graph(B)
    idx, seeds = _as_idx(goal_seeds[0]), _as_idx(goal_seeds[1])
    goal_set = set(idx.tolist())
    starts = _as_idx(start)
    if starts.size == 0 or (starts < 0).any() or (starts >= g.n).any():
        raise ValueError(f"start neuron(s) {starts.tolist()} out of range 0..{g.n - 1}")
    wf = Wavefront(g, idx, seeds, conf.max_waves, g._wave, record=record)
    t1 = time.perf_counter()
    try:
        if starts.size == 1:
            start = int(starts[0])
            status = wf.run_until(start)
        else:
            primary = starts[:max(1, int(conf.start_group))]
            status, start = wf.run_until_any(primary)
            if status == "no_path" and starts.size > primary.size:
                # the wavefront is complete: take the most preferred candidate it reached
                act = np.flatnonzero(wf.wave[starts] >= 0)
                if act.size:
                    status, start = "reached", int(starts[act[0]])
            start = int(starts[0]) if start < 0 else start
        t2 = time.perf_counter()
        if status != "reached":
            path, reason = [start], status
        else:
            cap = max(int(conf.max_step), int(wf.wave[start]) + 1)  # binds only if F can outvote beta
            path, reason = _walk(g, start, wf, goal_set, conf.lam, cap)
        waves, touched, trace = wf.w + 1, wf.n_touched, wf.trace
    finally:
        wf.reset()
    t3 = time.perf_counter()
    reached = reason == "goal"
    return PlanResult(reached=reached, neurons=np.asarray(path, _I64), steps=len(path) - 1,
                      first_move_step=0 if len(path) > 1 else -1,
                      first_move_update=waves if len(path) > 1 else -1,
                      reason=reason, mode="default", waves=waves, touched=touched, beta_trace=trace,
                      timing=dict(setup=t1 - t0, spread=t2 - t1, walk=t3 - t2, total=t3 - t0))


def plan(B: PlanGraph | sp.spmatrix, start: int, goal_idx: np.ndarray, conf: PlanConf,
         seeds: np.ndarray | None = None, gamma: np.ndarray | None = None, record: bool = False) -> PlanResult:
    """Dispatch on conf.mode. goal_idx (k,); seeds (k,) waves for default (zeros if None);
    gamma (k,) goal activity for faithful (ones if None)."""
    goal_idx = _as_idx(goal_idx)
    if conf.mode == "faithful":
        gam = np.ones(goal_idx.size) if gamma is None else np.asarray(gamma, np.float64)
        return plan_faithful(B, start, (goal_idx, gam), goal_idx, conf, record=record)
    sd = np.zeros(goal_idx.size, _I64) if seeds is None else _as_idx(seeds)
    return plan_default(B, start, (goal_idx, sd), conf, record=record)


# --------------------------------------------------------------------------------------------
# Closed loop (properties 3 and 4)
# --------------------------------------------------------------------------------------------


class ClosedLoop:
    """Plan and execute one step at a time on the sensed current neuron (default mode).

    set_goal(goal_seeds) starts a new wavefront from the goal group (idx (k,), seed waves (k,));
    the refractory set is cleared. set_goal(None) removes the goal: gamma = 0 and the activity
    decays by a factor q per step, q = theta ** (1 / release_steps), theta = 0.5 / (max_waves + 1)
    (half a wave quantum: below every live beta), so the loop follows the fading gradient for at
    most ``release_steps`` - 1 more moves and then stops (the paper's "cease seeking a goal when
    the signal drops below threshold").

    step(current) takes the sensed current neuron and returns the next neuron, or None
    (``status`` says why: "no_goal", "waiting" (spreading has not reached current yet: property 1),
    "arrived", "no_path", "max_waves", "stuck"). A perturbation is just a ``current`` other than the
    neuron returned last: the refractory set is then cleared (it exists to stop cycles along one
    uninterrupted descent, and would otherwise block the way back over neurons fired before the
    push), spreading resumes if current lies beyond the wavefront, and the walk continues from
    there along the best available path (property 4).

    waves_per_step: None spreads to the current neuron at once (planning is fast next to motion);
    an integer runs at most that many waves per call, the neural-time picture of property 1.
    """

    def __init__(self, B: PlanGraph | sp.spmatrix, conf: PlanConf, *, release_steps: int = 3,
                 waves_per_step: int | None = None) -> None:
        if release_steps < 1:
            raise ValueError("release_steps must be >= 1")
        self.g = as_graph(B)
        self.conf = conf
        self.waves_per_step = waves_per_step
        self.theta = 0.5 / (conf.max_waves + 1.0)
        self._q = self.theta ** (1.0 / release_steps)
        self._release_steps = release_steps
        self._wave = np.full(self.g.n, -1, np.int32)
        self._fired = np.zeros(self.g.n, bool)
        self._fired_list: list[int] = []
        self._front: Wavefront | None = None
        self._goal_key: bytes | None = None
        self._goal_set: set[int] = set()
        self._gain = 1.0
        self._release_left = -1  # -1: a goal is present; k >= 0: steps left before activity is gone
        self._expected: int | None = None
        self.status = "no_goal"

    # -- goal -----------------------------------------------------------------------------------
    def set_goal(self, goal_seeds: tuple[np.ndarray, np.ndarray] | None) -> None:
        """A new goal group (recomputes spreading, clears refractoriness) or None (releases)."""
        if goal_seeds is None:
            if self._front is not None and self._release_left < 0:
                self._release_left = self._release_steps
            return
        idx, seeds = _as_idx(goal_seeds[0]), _as_idx(goal_seeds[1])
        key = idx.tobytes() + b"|" + seeds.tobytes()
        if key == self._goal_key and self._front is not None and self._release_left < 0:
            return  # the same goal: keep the spreading state
        self._drop()
        self._front = Wavefront(self.g, idx, seeds, self.conf.max_waves, self._wave)
        self._goal_key, self._goal_set = key, set(idx.tolist())
        self.status = "waiting"

    def _drop(self) -> None:
        if self._front is not None:
            self._front.reset()
        self._front, self._goal_key, self._goal_set = None, None, set()
        self._clear_fired()
        self._gain, self._release_left, self._expected = 1.0, -1, None

    def _clear_fired(self) -> None:
        if self._fired_list:
            self._fired[np.asarray(self._fired_list, _I64)] = False
        self._fired_list = []

    # -- activity ---------------------------------------------------------------------------------
    def beta(self, idx: np.ndarray) -> np.ndarray:
        """Current beta of neurons idx (k,) (0 without a goal)."""
        idx = _as_idx(idx)
        if self._front is None:
            return np.zeros(idx.size)
        return self._gain * self._front.beta(idx)

    # -- one step -------------------------------------------------------------------------------
    def step(self, current: int) -> int | None:
        """The next neuron from the sensed ``current``, or None (see ``status``)."""
        current = int(current)
        if self._front is None:
            self.status = "no_goal"
            return None
        if self._release_left >= 0:  # no goal: gamma = 0, activity decays below threshold
            if self._release_left == 0:
                self._drop()
                self.status = "no_goal"
                return None
            self._release_left -= 1
            self._gain *= self._q
        elif self._wave[current] < 0:  # spreading has not reached current: do not move yet
            st = self._front.run_until(current, self.waves_per_step)
            if st != "reached":
                self.status = st
                return None
        if self._expected is not None and current != self._expected:
            self._clear_fired()  # perturbation: start a new uninterrupted descent from current
        if not self._fired[current]:
            self._fired[current] = True
            self._fired_list.append(current)
        n, b_n = _choose(self.g, current, self.beta, self._fired, self.conf.lam, self.theta)
        if current in self._goal_set and (n < 0 or b_n <= float(self.beta(current)[0])):
            self.status, self._expected = "arrived", None
            return None
        if n < 0:
            self.status, self._expected = ("no_goal" if self._release_left >= 0 else "stuck"), None
            return None
        self.status, self._expected = "moving", n
        return n
