"""Compiled kernels of weighted mode (numba): spreading whose arrival time depends on the synapse
weights, and the walk back along the arrivals.

A synapse of weight F passes activity after ``1 + kappa (1 - F / F_max)`` time units (the paper's
"facility": a strong, often practised link is an easy move, so activity crosses it sooner), so a
neuron's arrival time is its cheapest path to the goal group under those delays: a Dijkstra
search backwards from the goal group, over the touched part of the map only, stopped as soon as a
start neuron's arrival is final. Arrays as in kernels.py; heap of (time, neuron) with lazy
deletion, grown by doubling.
"""

from __future__ import annotations

import numba
import numpy as np

STATUS = ("reached", "no_path", "max_waves")


@numba.njit(cache=True, nogil=True)
def _push(hk, hv, size, key, val):
    """Push (key, val) onto the binary min-heap hk/hv of ``size`` items; returns (hk, hv, size)
    (new arrays when it grew)."""
    if size == hk.size:
        nk = np.empty(2 * hk.size, np.float64)
        nv = np.empty(2 * hv.size, np.int32)
        nk[:size] = hk[:size]
        nv[:size] = hv[:size]
        hk, hv = nk, nv
    i = size
    hk[i], hv[i] = key, val
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return hk, hv, size + 1


@numba.njit(cache=True, nogil=True)
def _pop(hk, hv, size):
    """Pop the smallest item; returns (key, val, size)."""
    key, val = hk[0], hv[0]
    size -= 1
    if size > 0:
        hk[0], hv[0] = hk[size], hv[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and hk[c + 1] < hk[c]:
                c += 1
            if hk[i] <= hk[c]:
                break
            hk[c], hk[i] = hk[i], hk[c]
            hv[c], hv[i] = hv[i], hv[c]
            i = c
    return key, val, size


@numba.njit(cache=True, nogil=True)
def spread(indptr, indices, data, dist, via, touched, seed_idx, seed_t, blocked, is_target, limit,
           kappa, inv_fmax):
    """Arrival times from the goal group backwards through B, until a target's is final.

    indptr, indices, data: CSR of B.T (row j = predecessors i of j, data = F[i, j]). dist (N,)
    float64, inf on entry: arrival times (written). via (N,) int32, -1 on entry: the successor
    each neuron's activity came from (written). touched (N,) int32: the neurons given a time, in
    that order (written). seed_idx (k,) int64, seed_t (k,) float64: goal neurons and the time
    each starts firing. blocked: (N,) bool inhibited neurons, or (0,). is_target (N,) bool: the
    start image. limit: the latest arrival time kept. Returns (status: 0 reached / 1 no_path /
    2 max_waves (some arrival fell beyond limit), the target reached or -1, touched count).
    """
    no_block = blocked.size == 0
    hk = np.empty(1024, np.float64)
    hv = np.empty(1024, np.int32)
    size = 0
    nt = 0
    for s in range(seed_idx.size):
        g = seed_idx[s]
        t = seed_t[s]
        if t < dist[g]:
            if dist[g] == np.inf:
                touched[nt] = g
                nt += 1
            dist[g] = t
            hk, hv, size = _push(hk, hv, size, t, g)
    cut = False
    while size > 0:
        d, v, size = _pop(hk, hv, size)
        if d > dist[v]:
            continue  # a stale entry
        if is_target[v]:
            return 0, v, nt
        for q in range(indptr[v], indptr[v + 1]):
            i = indices[q]
            if not no_block and blocked[i]:
                continue
            nd = d + 1.0 + kappa * (1.0 - data[q] * inv_fmax)
            if nd > limit:
                cut = True
                continue
            if nd < dist[i]:
                if dist[i] == np.inf:
                    touched[nt] = i
                    nt += 1
                dist[i] = nd
                via[i] = v
                hk, hv, size = _push(hk, hv, size, nd, i)
    return (2 if cut else 1), -1, nt


@numba.njit(cache=True, nogil=True)
def walk(via, start, path):
    """The path from ``start`` along the arrivals (via) to the goal neuron its activity came
    from; path: (N,) int64 output. Returns the path length."""
    L = 0
    r = start
    while r >= 0 and L < path.size:
        path[L] = r
        L += 1
        r = via[r]
    return L


@numba.njit(cache=True, nogil=True)
def clear(dist, via, touched, nt):
    """Restore dist to inf and via to -1 on the touched neurons."""
    for k in range(nt):
        i = touched[k]
        dist[i] = np.inf
        via[i] = -1
