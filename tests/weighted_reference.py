"""Weighted mode's spreading kernel as it was before its delays were precomputed and its buckets
became arrays (shared/planning/weighted_kernels.py at commit 49ec96b): float64 arrival ticks, the
delay computed at each synapse, buckets as linked lists of pooled entries. Kept as the reference
the new kernel must match operation for operation (tests/unit/test_weighted_mode.py); not used by
reach itself.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def _arrive(n, t, frm, dist, via, touched, nt, head, ring, e_node, e_next, used, free):
    """Neuron n's activity arrives at tick t from its successor frm (-1: n is a goal neuron):
    record it and put n in tick t's bucket. Returns (nt, e_node, e_next, used, free), the entry
    arrays new when the pool grew."""
    if dist[n] == np.inf:
        touched[nt] = n
        nt += 1
    dist[n] = t
    via[n] = frm
    if free >= 0:
        e = free
        free = e_next[e]
    else:
        if used == e_node.size:
            nn = np.empty(2 * used, np.int32)
            nx = np.empty(2 * used, np.int64)
            nn[:used] = e_node[:used]
            nx[:used] = e_next[:used]
            e_node, e_next = nn, nx
        e = used
        used += 1
    b = t % ring
    e_node[e] = n
    e_next[e] = head[b]
    head[b] = e
    return nt, e_node, e_next, used, free


@numba.njit(cache=True, nogil=True)
def spread(indptr, indices, data, dist, via, touched, seed_idx, seed_tick, blocked, is_target, limit,
           base, span, inv_fmax):
    """Arrival times from the goal group backwards through B, until a target's is final.

    Time runs in integer ticks; a synapse of weight F delays activity by
    ``round(base + span (1 - F inv_fmax))`` ticks (>= base >= 1), so the search is Dial's
    bucket queue: one bucket per tick in a ring of buckets, O(1) per arrival (a
    binary heap cost 5x the wavefront on the same touched part). The ring has max-delay + 2 buckets.

    indptr, indices, data: CSR of B.T (row j = predecessors i of j, data = F[i, j]). dist (N,)
    float64, inf on entry: arrival ticks (written). via (N,) int32, -1 on entry: the successor
    each neuron's activity came from (written). touched (N,) int32: the neurons given a time, in
    that order (written). seed_idx (k,) int64, seed_tick (k,) int64, sorted by tick: goal neurons
    and the tick each starts firing. blocked: (N,) bool inhibited neurons, indexed like dist (on
    the compact map: gathered onto its nodes, Numbering.mask), or (0,). is_target (N,) bool: the
    start image. limit: the latest arrival tick kept. Returns (status: 0 reached /
    1 no_path / 2 max_waves (an arrival that would have improved a neuron's time, or a goal
    neuron's seed, fell beyond limit), the target reached or -1, touched count).
    """
    no_block = blocked.size == 0
    ring = int(base + span + 0.5) + 2
    head = np.full(ring, -1, np.int64)
    e_node = np.empty(4096, np.int32)  # the bucket entries: pooled, linked per bucket, grown by doubling
    e_next = np.empty(4096, np.int64)
    free = -1
    used = 0
    pending = 0
    nt = 0
    ns = seed_idx.size
    s = 0
    cut = False
    cur = seed_tick[0] if ns else 0
    while pending > 0 or s < ns:
        if pending == 0 and seed_tick[s] > cur:
            cur = seed_tick[s]  # nothing in flight: jump to the next goal neuron's tick
        while s < ns and seed_tick[s] == cur:  # goal neurons starting now
            g = seed_idx[s]
            s += 1
            if cur > limit:
                cut = True  # a goal neuron that would start firing after the latest time kept
            elif cur < dist[g] and (no_block or not blocked[g]):
                nt, e_node, e_next, used, free = _arrive(g, cur, -1, dist, via, touched, nt, head, ring, e_node,
                                                         e_next, used, free)
                pending += 1
        b = cur % ring
        e = head[b]
        head[b] = -1
        while e >= 0:
            v = e_node[e]
            nxt = e_next[e]
            e_next[e] = free  # the entry back to the free list
            free = e
            pending -= 1
            e = nxt
            if dist[v] != cur:
                continue  # stale: v arrived earlier by another path
            if is_target[v]:
                return 0, v, nt
            for q in range(indptr[v], indptr[v + 1]):
                i = indices[q]
                if not no_block and blocked[i]:
                    continue
                nd = cur + int(base + span * (1.0 - data[q] * inv_fmax) + 0.5)
                if nd < dist[i] and nd > limit:
                    cut = True  # an arrival that would improve, but too late (max_waves, not no_path)
                elif nd < dist[i]:
                    nt, e_node, e_next, used, free = _arrive(i, nd, v, dist, via, touched, nt, head, ring, e_node,
                                                             e_next, used, free)
                    pending += 1
        cur += 1
    return (2 if cut else 1), -1, nt


@numba.njit(cache=True, nogil=True)
def clear(dist, via, touched, nt):
    """Restore dist to inf and via to -1 on the touched neurons."""
    for k in range(nt):
        i = touched[k]
        dist[i] = np.inf
        via[i] = -1
