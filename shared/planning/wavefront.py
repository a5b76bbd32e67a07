"""The wavefront: default mode's spreading activation, from a goal group backwards through B.

A neuron's activation encodes its ARRIVAL ORDER (a latency code, beta_i = 1 - wave_i /
(max_waves + 1)), so beta keeps a gradient everywhere instead of saturating as eq. 3's does, and
spreading can stop as soon as it reaches the start. One wave is a sparse row gather on B.T over
the frontier (no loop over neurons), so a plan touches only the part of the map it activates.
"""

from __future__ import annotations

import numpy as np

from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.sparse import EMPTY, I64, as_idx, dedupe, row_positions


class Wavefront:
    """Spreading activation from a goal group backwards through B, one wave per update.

    Wave w activates (a) the predecessors of wave w - 1's neurons (i with B[i, frontier] > 0) that
    are not yet active and (b) the goal neurons whose seed wave is w. A neuron's wave is thus
    min over goal neurons g of (seed_g + hops from it to g along synapses). Latency code:
    beta_i = 1 - wave_i / (max_waves + 1) in (0, 1], 0 where inactive.

    scratch: the caller's Scratch; the wavefront writes its ``wave`` (the arrival waves, -1 =
    inactive) and ``stamp``, and reset() restores ``wave`` to -1.
    blocked: (N,) bool, inhibited neurons (obstacles): never activated, so spreading does not
    pass them and their beta stays 0; None: none.
    """

    def __init__(self, g: PlanGraph, idx: np.ndarray, seeds: np.ndarray, max_waves: int,
                 scratch: Scratch, record: bool = False, blocked: np.ndarray | None = None) -> None:
        idx, seeds = as_idx(idx), as_idx(seeds)
        if idx.size != seeds.size:
            raise ValueError(f"goal idx ({idx.size}) and seed waves ({seeds.size}) differ in length")
        if idx.size == 0:
            raise ValueError("empty goal group")
        if (idx < 0).any() or (idx >= g.n).any():
            raise ValueError("goal neuron index out of range")
        if (seeds < 0).any():
            raise ValueError("seed waves must be >= 0")
        order = np.argsort(seeds, kind="stable")
        self.g, self.max_waves, self.wave, self.record = g, int(max_waves), scratch.wave, record
        self._stamp = scratch.stamp
        self._blocked = blocked
        self._seed_idx, self._seed_w, self._next_seed = idx[order], seeds[order], 0
        self._seed_list, self._seed_n = self._seed_w.tolist(), int(idx.size)
        self.w = -1  # the last wave computed
        self.frontier = EMPTY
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
            cand = P.indices[row_positions(P.indptr, f, g.p_ends)]  # predecessors i: B[i, f] > 0
        ns = self._next_seed
        if ns < self._seed_n and self._seed_list[ns] <= w:  # goal neurons seeded at this wave
            j = int(np.searchsorted(self._seed_w, w, side="right"))
            cand = np.concatenate([cand, self._seed_idx[ns:j].astype(np.int32)])
            self._next_seed = j
        cand = cand[self.wave[cand] < 0]
        if self._blocked is not None:
            cand = cand[~self._blocked[cand]]
        if cand.size > 1:
            cand = dedupe(cand, self._stamp)
        self.wave[cand] = w
        self.frontier, self.w = cand, w
        if cand.size:
            self.touched.append(cand)
            self.n_touched += cand.size
            if self.record:
                self.trace.append((w, cand.astype(I64), self.beta(cand)))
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
        targets = as_idx(targets)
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
        return np.sort(np.concatenate(self.touched)) if self.touched else EMPTY

    def beta(self, idx: np.ndarray) -> np.ndarray:
        """Latency-coded beta of neurons idx (k,): 1 - wave / (max_waves + 1), 0 if inactive."""
        w = self.wave[idx]
        return np.where(w >= 0, 1.0 - w / (self.max_waves + 1.0), 0.0)

    def reset(self) -> None:
        """Restore the wave buffer to all -1 (O(touched))."""
        if self.touched:
            self.wave[np.concatenate(self.touched)] = -1
        self.touched, self.frontier, self.n_touched = [], EMPTY, 0


def path_exists(g: PlanGraph, start: int, goal: np.ndarray, scratch: Scratch) -> bool:
    """Whether some directed path along synapses leads from start into the goal set (k,)."""
    wf = Wavefront(g, goal, np.zeros(goal.size, I64), g.n, scratch)
    try:
        return wf.run_until(start) == "reached"
    finally:
        wf.reset()
