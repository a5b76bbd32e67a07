"""Compiled kernels of default mode (numba): the wavefront's waves and the walk, neuron by neuron,
and the counting sort of a goal image's seed waves (``stable_order``).

Why compiled: the numpy wavefront paid tens of microseconds of interpreter and temporary arrays
per wave however few neurons it touched, and a plan takes tens to hundreds of waves; a loop over
the touched synapses in machine code costs what the graph costs (docs/measurements/planning.md,
section "where the time goes"). The kernels compute exactly what the numpy code computed (same
waves, same floating-point operations in the walk), so plans are bit-identical
(tests/unit/test_planning_kernels.py compares them with the numpy reference).

Compiled on first use (lazily, per argument dtypes) and cached on disk (``cache=True``, in
__pycache__ next to this file), so only the first process after a change pays the compile
(about a second per kernel). ``nogil=True``: concurrent plans on one graph run in parallel.

``spread`` prefetches in three stages along the frontier: the row bounds of the neuron ``3 * ahead``
places further on, the row of the one ``2 * ahead`` on (its bounds fetched by then), and the first
predecessor's wave of the one ``ahead`` on (its row fetched by then) (shared/planning/prefetch.py;
chosen on the synthetic 8.6e6-neuron map: 0.66-0.77 of the time per plan of the two-stage prefetch
before it, which took 0.83-0.91 of none; docs/measurements/planning.md); ``ahead = 0`` reads as
before.

Status codes of ``spread`` (see STATUS): 0 reached, 1 no_path, 2 max_waves, 3 waiting.
Reason codes of ``walk`` (see REASON): 0 goal, 1 stuck, 2 max_step.
"""

from __future__ import annotations

import numba
import numpy as np

from reach.shared.planning.prefetch import prefetch

STATUS = ("reached", "no_path", "max_waves", "waiting")
REASON = ("goal", "stuck", "max_step")
# frontier places: spread prefetches the row bounds 3 * AHEAD ahead, the row 2 * AHEAD ahead and its
# first predecessor's wave AHEAD ahead (read at every call by Wavefront, so a benchmark may set it to 0)
AHEAD = 8


@numba.njit(cache=True, nogil=True)
def _activate(c, w, wave, queue, tail, blocked):
    """Activate neuron c at wave w unless it is active or blocked; returns the new queue tail."""
    if wave[c] < 0 and (blocked.size == 0 or not blocked[c]):
        wave[c] = w
        queue[tail] = c
        tail += 1
    return tail


@numba.njit(cache=True, nogil=True)
def spread(indptr, indices, wave, queue, head, tail, w, seed_idx, seed_w, next_seed, blocked,
           targets, limit, max_new, ahead=AHEAD):
    """Run waves until a stop condition, as Wavefront.run_until_any's loop did, checked in order
    before each wave: one of ``targets`` active (0), nothing left to activate (1), wave ``limit``
    reached (2), ``max_new`` waves run (3; max_new < 0: no such cap).

    indptr (N + 1,), indices (nnz,): CSR of B.T (row j = predecessors of j). wave (N,) int32: the
    arrival waves, -1 inactive (written). queue (N,) int32: the active neurons in arrival order;
    queue[head:tail] is the last wave's (the frontier). w: the last wave computed (-1 before the
    first). seed_idx, seed_w (k,) int64: goal neurons sorted by seed wave; next_seed: the first
    not yet seeded. blocked: (N,) bool inhibited neurons, indexed like wave (on the compact map:
    the mask gathered onto its nodes, Numbering.mask), or (0,) for none. targets (t,) int64.
    ahead: frontier places to prefetch ahead (0: none; the values computed are the same).
    Returns (status, head, tail, w, next_seed, the first of targets in order that is active or -1).
    """
    done = 0
    n_seeds = seed_idx.size
    no_block = blocked.size == 0
    while True:
        for t in targets:
            if wave[t] >= 0:
                return 0, head, tail, w, next_seed, t
        if head == tail and next_seed >= n_seeds:
            return 1, head, tail, w, next_seed, -1
        if w >= limit:
            return 2, head, tail, w, next_seed, -1
        if max_new >= 0 and done >= max_new:
            return 3, head, tail, w, next_seed, -1
        # one wave: the not yet active predecessors of the frontier, then the goal neurons seeded now;
        # the inner loop is written out (through _activate, with range(head, tail), it measured 52
        # instead of 17 ns per synapse on a 5e4-neuron random graph)
        w += 1
        start = tail
        for p in range(head, start):
            # start the memory reads of the rows to come (a prefetch changes nothing); written out here
            # and in weighted_kernels.spread: one inlined helper for both measured 2.67x slower per
            # plan on the 1e6 map (docs/measurements/planning.md, "Three stages")
            if ahead > 0:
                if p + 3 * ahead < start:
                    prefetch(indptr, queue[p + 3 * ahead])
                if p + 2 * ahead < start:  # its bounds were asked for ahead places ago
                    prefetch(indices, indptr[queue[p + 2 * ahead]])
                if p + ahead < start:  # its row was asked for ahead places ago
                    r_next = queue[p + ahead]
                    a = indptr[r_next]
                    if a < indptr[r_next + 1]:
                        prefetch(wave, indices[a])
            r = queue[p]
            for q in range(indptr[r], indptr[r + 1]):
                c = indices[q]
                if wave[c] < 0 and (no_block or not blocked[c]):
                    wave[c] = w
                    queue[tail] = c
                    tail += 1
        while next_seed < n_seeds and seed_w[next_seed] <= w:
            tail = _activate(seed_idx[next_seed], w, wave, queue, tail, blocked)
            next_seed += 1
        head = start
        done += 1


@numba.njit(cache=True, nogil=True)
def _is_goal(goals, r):
    """Whether r is in the sorted array goals."""
    k = np.searchsorted(goals, r)
    return k < goals.size and goals[k] == r


@numba.njit(cache=True, nogil=True)
def _choose(indptr, indices, data, wave, fired, r, lam, mw1):
    """competition.choose on the latency code with the refractory set ``fired``: the successor n
    of r with beta_n > 0, not fired, of the largest chi = lam beta_n + F[r, n] (the first on a
    tie), or -1; beta_n = 1 - wave_n / mw1."""
    best, n = -np.inf, -1
    for q in range(indptr[r], indptr[r + 1]):
        c = indices[q]
        if wave[c] < 0 or fired[c]:
            continue
        b = 1.0 - wave[c] / mw1
        if b <= 0.0:
            continue
        chi = lam * b + np.float64(data[q])
        if n < 0 or chi > best:
            best, n = chi, c
    return n


@numba.njit(cache=True, nogil=True)
def walk(indptr, indices, data, wave, fired, goals, ids, start, lam, mw1, max_steps, path):
    """Default mode's walk (modes/default.py's docstring): Alg. 2's competition from ``start`` on
    the latency code until a goal neuron with no successor of higher beta.

    indptr, indices, data: CSR of B (row r = successors n, F[r, n]). wave (N,) int32: arrival
    waves. fired (N,) bool, all False on entry and on return (used as the walk's visited set).
    goals: the goal neurons, sorted (repeats allowed), as neurons of the map: ids (nc,) int64 the
    neuron at each position of the numbering the other arrays are in (PlanGraph.nodes), or (0,)
    when positions are neurons (the goal test looks up ids[r]: no sort of the goals in the
    numbering, 0.45 ms for 10,000). lam: lambda; mw1: max_waves + 1.0.
    path: (>= max_steps + 2,) int64 output. Returns (path length, reason code). The greedy step uses chi - lambda =
    F[r, n] - (lam / mw1) wave_n, the numpy code's exact arithmetic; a winner that fired already
    (only possible when F can outvote beta) is replaced by _choose with the refractory set.
    """
    lq = lam / mw1
    path[0] = start
    fired[start] = True
    L = 1
    reason = 0
    while True:
        r = path[L - 1]
        lo, hi = indptr[r], indptr[r + 1]
        n = -1
        if hi > lo:
            best, k = -np.inf, lo
            for q in range(lo, hi):
                wv = wave[indices[q]]
                chi = -np.inf if wv < 0 else np.float64(data[q]) - lq * wv
                if q == lo or chi > best:
                    best, k = chi, q
            if wave[indices[k]] >= 0:
                n = indices[k]
        if n >= 0 and fired[n]:  # cannot happen on a static latency code; kept for safety
            n = _choose(indptr, indices, data, wave, fired, r, lam, mw1)
        if _is_goal(goals, r if ids.size == 0 else ids[r]) and (n < 0 or wave[n] >= wave[r]):  # no successor of higher beta
            reason = 0
            break
        if n < 0:
            reason = 1
            break
        if L > max_steps:
            reason = 2
            break
        path[L] = n
        fired[n] = True
        L += 1
    for i in range(L):
        fired[path[i]] = False
    return L, reason


@numba.njit(cache=True, nogil=True)
def clear(wave, queue, tail):
    """wave[queue[:tail]] = -1 without the GIL (a reset is random writes over the touched part:
    about a tenth of a plan on the eight-start model, which concurrent plans can overlap)."""
    for i in range(tail):
        wave[queue[i]] = -1


@numba.njit(cache=True, nogil=True)
def stable_order(keys, top, out):
    """out = np.argsort(keys, kind="stable") for keys (k,) int64 in 0..top: a counting sort, O(k +
    top). Why: a goal image's seed waves are small integers, and numpy's stable argsort of 10,000
    of them took 0.40 ms, a tenth of a plan with a wide goal image (docs/measurements/planning.md)."""
    count = np.zeros(top + 2, np.int64)
    for i in range(keys.size):
        count[keys[i] + 1] += 1
    for v in range(1, top + 2):
        count[v] += count[v - 1]
    for i in range(keys.size):
        v = keys[i]
        out[count[v]] = i
        count[v] += 1
