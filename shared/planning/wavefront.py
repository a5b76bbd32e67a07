"""The wavefront: default mode's spreading activation, from a goal group backwards through B.

A neuron's activation encodes its ARRIVAL ORDER (a latency code, beta_i = 1 - wave_i /
(max_waves + 1)), so beta keeps a gradient everywhere instead of saturating as eq. 3's does, and
spreading can stop as soon as it reaches the start. The waves run in a compiled kernel
(shared/planning/kernels.py) over the frontier's predecessors, so a plan touches only the part of
the map it activates and pays no interpreter overhead per wave.
"""

from __future__ import annotations

import numpy as np

from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.sparse import EMPTY, I64, as_idx



def compiled_kernels():
    """The compiled kernels, imported on the first plan (numba loads in about 0.4 s; processes that
    import the planning package without planning do not pay it)."""
    from reach.shared.planning import kernels
    return kernels


def seed_order(seeds: np.ndarray) -> np.ndarray:
    """np.argsort(seeds, kind="stable") (k,) int64 for seed waves (k,) int64 >= 0: by a counting
    sort (kernels.stable_order) when their range is small against k, as a goal image's is."""
    seeds = np.asarray(seeds, np.int64)
    top = int(seeds.max()) if seeds.size else 0
    if seeds.size < 64 or top > 4 * seeds.size + 1024 or int(seeds.min()) < 0:
        return np.argsort(seeds, kind="stable")
    out = np.empty(seeds.size, np.int64)
    compiled_kernels().stable_order(seeds, top, out)
    return out


def check_goal(n: int, idx: np.ndarray, seeds: np.ndarray, blocked: np.ndarray | None) -> None:
    """ValueError naming what is wrong with a goal group on a map of n neurons: neurons idx (k,),
    their seed waves (k,) and the inhibited neurons blocked ((n,) bool or None). The compiled
    kernels do not check bounds, so every spreading checks this first."""
    if idx.size != seeds.size:
        raise ValueError(f"goal idx ({idx.size}) and seed waves ({seeds.size}) differ in length")
    if idx.size == 0:
        raise ValueError("empty goal group")
    if (idx < 0).any() or (idx >= n).any():
        raise ValueError("goal neuron index out of range")
    if (seeds < 0).any():
        raise ValueError("seed waves must be >= 0")
    if blocked is not None and np.shape(blocked) != (n,):
        raise ValueError(f"blocked must be ({n},) bool, got shape {np.shape(blocked)}")


class Wavefront:
    """Spreading activation from a goal group backwards through B, one wave per update.

    Wave w activates (a) the predecessors of wave w - 1's neurons (i with B[i, frontier] > 0) that
    are not yet active and (b) the goal neurons whose seed wave is w. A neuron's wave is thus
    min over goal neurons g of (seed_g + hops from it to g along synapses). Latency code:
    beta_i = 1 - wave_i / (max_waves + 1) in (0, 1], 0 where inactive.

    It runs on the compact map (PlanGraph.nodes, cP) when every goal neuron has a synapse (always
    on a model's connected neurons) and ``compact``, else on the whole map; the waves are the same
    (each row keeps its synapses' order, so even the arrival order within a wave is). Neurons in and
    out of it (goal group, targets, frontier, trace, wave_of, run_all) are the map's indices.

    scratch: the caller's Scratch (its on_nodes() part on the compact map); the wavefront writes
    its ``wave`` (the arrival waves, -1 = inactive, in the wavefront's own numbering: ``ids``
    maps it to neurons, None = the identity) and ``queue`` (the active neurons in arrival order,
    each wave a contiguous run), and reset() restores ``wave`` to -1.
    blocked: (N,) bool, inhibited neurons (obstacles): never activated, so spreading does not
    pass them and their beta stays 0; None: none.
    record: keep ``trace``, (wave, its neurons (k,) int64 in arrival order, their beta (k,)) per wave.
    """

    def __init__(self, g: PlanGraph, idx: np.ndarray, seeds: np.ndarray, max_waves: int,
                 scratch: Scratch, record: bool = False, blocked: np.ndarray | None = None,
                 compact: bool = True) -> None:
        idx, seeds = as_idx(idx), as_idx(seeds)
        check_goal(g.n, idx, seeds, blocked)
        order = seed_order(seeds)
        self.num = g.numbering(idx, compact)
        self.compact, self.ids, self._P = self.num.compact, self.num.ids, self.num.P
        sc = self.num.scratch(scratch)
        self._seed_idx = self.num.local(idx)[order]
        self._blocked = self.num.mask(blocked)  # on the compact map: gathered onto its nodes
        self.g, self.max_waves, self.wave, self.record = g, int(max_waves), sc.wave, record
        self.scratch = sc  # the scratch of the wavefront's numbering (the walk's refractory set)
        self._queue = sc.queue
        self._seed_w, self._next_seed = seeds[order], 0
        self.w = -1  # the last wave computed
        self._head = self._tail = 0  # queue[head:tail]: the frontier (the last wave's neurons)
        self.trace: list[tuple[int, np.ndarray, np.ndarray]] = []

    def _neurons(self, k: np.ndarray) -> np.ndarray:
        """The map's indices (int64) of positions k in the wavefront's numbering."""
        return self.num.neurons(k)

    def local(self, idx: np.ndarray) -> np.ndarray:
        """Neurons idx (k,) in the wavefront's numbering (int64; -1 for a neuron off the compact map)."""
        return self.num.local(as_idx(idx))

    @property
    def frontier(self) -> np.ndarray:
        """The last wave's neurons (k,) int32 (a copy)."""
        return self._neurons(self._queue[self._head:self._tail]).astype(np.int32)

    @property
    def active(self) -> np.ndarray:
        """The active neurons (m,) int64, in arrival order."""
        return self._neurons(self._queue[:self._tail])

    @property
    def n_touched(self) -> int:
        """How many neurons are active."""
        return self._tail

    @property
    def exhausted(self) -> bool:
        """No wave can activate anything more."""
        return self._head == self._tail and self._next_seed >= self._seed_idx.size

    def _spread(self, targets: np.ndarray, limit: int, max_new: int | None) -> tuple[str, int]:
        """Waves until a target is active, exhaustion, wave ``limit`` or ``max_new`` waves
        (kernels.spread, same checks in the same order); returns (status, the first active target
        or -1). With ``record``, one wave per kernel call, so that each wave lands in the trace."""
        if targets.size and (targets.min() < 0 or targets.max() >= self.g.n):
            raise ValueError("target neuron index out of range")  # the kernel does not check bounds
        t_loc = self.local(targets)
        t_loc = t_loc[t_loc >= 0]  # off the compact map a target is never active (no synapse, not a goal neuron)
        k = compiled_kernels()
        P = self._P
        step = -1 if max_new is None else int(max_new)
        if self.record and step != 0:
            step = 1
        done = 0
        while True:
            w0 = self.w
            code, self._head, self._tail, self.w, self._next_seed, hit = k.spread(
                P.indptr, P.indices, self.wave, self._queue, self._head, self._tail, self.w,
                self._seed_idx, self._seed_w, self._next_seed, self._blocked, t_loc, limit, step, k.AHEAD)
            hit = int(hit) if hit < 0 else int(self._neurons(np.array([hit]))[0])
            if not self.record:
                return k.STATUS[code], hit
            if self.w > w0 and self._tail > self._head:
                new = self._neurons(self._queue[self._head:self._tail])
                self.trace.append((self.w, new, self.beta(new)))
            done += self.w - w0
            # code 3: one wave ran and nothing stops the spreading: go on unless max_new ran
            if code != 3 or (max_new is not None and done >= max_new):
                return k.STATUS[code], hit

    def advance(self) -> np.ndarray:
        """Compute wave w + 1 (unless exhausted); return its new neurons (k,) int32."""
        w0 = self.w
        self._spread(EMPTY, self.w + 1, 1)
        return self.frontier if self.w > w0 else EMPTY.astype(np.int32)

    def run_until(self, target: int, max_new_waves: int | None = None) -> str:
        """Spread until ``target`` is active: "reached", "no_path", "max_waves" or "waiting"
        (when ``max_new_waves`` waves ran without reaching it)."""
        return self._spread(as_idx(target), self.max_waves, max_new_waves)[0]

    def run_until_any(self, targets: np.ndarray, max_new_waves: int | None = None) -> tuple[str, int]:
        """Spread until any of ``targets`` (k,) is active; returns (status, the first of them, in
        the given order, that is active, or -1)."""
        return self._spread(as_idx(targets), self.max_waves, max_new_waves)

    def run_all(self, max_hops: int) -> np.ndarray:
        """Spread until exhausted or wave ``max_hops``; return the active neurons, sorted (m,)."""
        self._spread(EMPTY, int(max_hops), None)
        return np.sort(self._neurons(self._queue[:self._tail]))

    def wave_of(self, idx: int | np.ndarray) -> np.ndarray | int:
        """The arrival waves of neurons idx (k,) int32, -1 inactive; an int for an int."""
        if np.ndim(idx) == 0:
            return int(self.wave_of(np.array([int(idx)]))[0])
        loc = self.local(idx)
        if self.ids is None:
            return self.wave[loc]
        return np.where(loc >= 0, self.wave[np.maximum(loc, 0)], -1).astype(np.int32)

    def beta(self, idx: np.ndarray) -> np.ndarray:
        """Latency-coded beta of neurons idx (k,): 1 - wave / (max_waves + 1), 0 if inactive."""
        w = self.wave_of(as_idx(idx))
        return np.where(w >= 0, 1.0 - w / (self.max_waves + 1.0), 0.0)

    def reset(self) -> None:
        """Restore the wave buffer to all -1 (O(touched))."""
        if self._tail:
            compiled_kernels().clear(self.wave, self._queue, self._tail)
        self._head = self._tail = 0


def path_exists(g: PlanGraph, start: int, goal: np.ndarray, scratch: Scratch) -> bool:
    """Whether some directed path along synapses leads from start into the goal set (k,)."""
    wf = Wavefront(g, goal, np.zeros(goal.size, I64), g.n, scratch)
    try:
        return wf.run_until(start) == "reached"
    finally:
        wf.reset()
