"""Compiled kernels of weighted mode (numba): spreading whose arrival time depends on the synapse
weights, and the walk back along the arrivals.

A synapse of weight F passes activity after ``1 + kappa (1 - F / F_max)`` time units (the paper's
"facility": a strong, often practised link is an easy move, so activity crosses it sooner), so a
neuron's arrival time is its cheapest path to the goal group under those delays: a shortest-path
search backwards from the goal group (Dijkstra's, with Dial's bucket queue over integer ticks,
TICKS per time unit), over the touched part of the map only, stopped as soon as a start neuron's
arrival is final. Arrays as in kernels.py.

The delays in ticks are computed once per map and kappa (``delays``, cached by PlanGraph) instead
of at each synapse of each plan, arrival ticks are int32 (``UNREACHED``: none yet) and each bucket
is an array, not a linked list of pooled entries; the search does the same operations in the same
order as the kernel before (a neuron's time, the successor it came from, the touched order are
the same: tests/unit/test_weighted_mode.py compares it with that kernel, kept in
tests/weighted_reference.py), in 0.36-0.64 of the time on the eight-start model's plans
(benchmarks/measure_weighted_kernel.py; docs/measurements/planning.md, section "Locality order,
weighted spreading in ticks").
"""

from __future__ import annotations

import numba
import numpy as np

from reach.shared.planning.prefetch import prefetch
from reach.shared.planning.scratch import UNREACHED  # dist of a neuron no activity has reached

# bucket places: spread prefetches the row bounds of the neuron 3 * AHEAD pops ahead in the bucket,
# its row and delays 2 * AHEAD ahead, its own and its first predecessor's time AHEAD ahead (as
# kernels.spread does along the frontier; read at every call by modes/weighted.py, 0: none)
AHEAD = 8

STATUS = ("reached", "no_path", "max_waves")
TICKS = 12  # ticks per time unit (one unweighted wave): delays in thirds of F_max are exact


def delays(data: np.ndarray, kappa: float, inv_fmax: float) -> np.ndarray:
    """(nnz,) the delay in ticks of each synapse of weight data (nnz,) float32:
    round(TICKS (1 + kappa (1 - F inv_fmax))), as int(x + 0.5) of float64 x (the arithmetic of
    the kernel before, operation for operation); uint8 while the longest delay fits, else int32.
    Raises ValueError for kappa < 0 (a delay below one wave would break the bucket queue)."""
    if kappa < 0:
        raise ValueError(f"plan.facility (kappa) must be >= 0, got {kappa}")
    base, span = float(TICKS), float(kappa) * TICKS
    d = (base + span * (1.0 - np.asarray(data).astype(np.float64) * inv_fmax) + 0.5).astype(np.int64)
    return d.astype(np.uint8 if ring_size(kappa) - 2 < 255 else np.int32)


def ring_size(kappa: float) -> int:
    """Buckets in the ring: the longest delay + 2 (live arrivals span at most that many ticks)."""
    return int(TICKS + float(kappa) * TICKS + 0.5) + 2


@numba.njit(cache=True, nogil=True, inline="always")
def _push(buf, cnt, b, n):
    """Append neuron n to bucket b; returns buf, grown (doubled) when bucket b was full."""
    cap = buf.shape[1]
    if cnt[b] == cap:
        nb = np.empty((buf.shape[0], 2 * cap), np.int32)
        nb[:, :cap] = buf
        buf = nb
    buf[b, cnt[b]] = n
    cnt[b] += 1
    return buf


@numba.njit(cache=True, nogil=True)
def spread(indptr, indices, delay, dist, via, touched, seed_idx, seed_tick, blocked, is_target, limit, ring,
           ahead=AHEAD):
    """Arrival times from the goal group backwards through B, until a target's is final.

    Time runs in integer ticks; a synapse delays activity by ``delay[q]`` ticks (>= TICKS, see
    ``delays``), so the search is Dial's bucket queue: one bucket per tick in a ring of ``ring``
    buckets (ring_size), O(1) per arrival (a binary heap cost 5x the wavefront on the same
    touched part). A bucket is popped last in, first out (no arrival lands in the bucket being
    popped: every delay is >= 1 tick). Memory: ring x the fullest bucket's length (each growth
    doubles every bucket): about 14 MB at kappa 1 on the eight-start model, but at kappa 100 with
    equal weights a wave of 1e5 neurons in one bucket would take 0.6 GB; PlanConf bounds kappa.

    indptr, indices: CSR of B.T (row j = predecessors i of j); delay (nnz,) uint8 or int32, aligned
    with indices. dist (N,) int32, UNREACHED on entry: arrival ticks (written). via (N,) int32, -1
    on entry: the successor each neuron's activity came from (written). touched (N,) int32: the
    neurons given a time, in that order (written). seed_idx (k,) int64, seed_tick (k,) int64,
    sorted by tick: goal neurons and the tick each starts firing. blocked: (N,) bool inhibited
    neurons, indexed like dist (on the compact map: gathered onto its nodes, Numbering.mask), or
    (0,). is_target (N,) bool: the start image. limit: the latest arrival tick kept. ahead: bucket
    places to prefetch ahead (0: none; the values computed are the same). Returns
    (status: 0 reached / 1 no_path / 2 max_waves (an arrival that would have improved a neuron's
    time, or a goal neuron's seed, fell beyond limit), the target reached or -1, touched count).
    """
    no_block = blocked.size == 0
    buf = np.empty((ring, max(16, 8192 // ring)), np.int32)  # bucket b: buf[b, :cnt[b]]
    cnt = np.zeros(ring, np.int64)
    pending = 0
    nt = 0
    ns = seed_idx.size
    s = 0
    cut = False
    cur = seed_tick[0] if ns else 0
    while pending > 0 or s < ns:
        if pending == 0 and seed_tick[s] > cur:
            cur = seed_tick[s]  # nothing in flight: jump to the next goal neuron's tick
        b = cur % ring
        while s < ns and seed_tick[s] == cur:  # goal neurons starting now
            g = seed_idx[s]
            s += 1
            if cur > limit:
                cut = True  # a goal neuron that would start firing after the latest time kept
            elif cur < dist[g] and (no_block or not blocked[g]):
                if dist[g] == UNREACHED:
                    touched[nt] = g
                    nt += 1
                dist[g] = cur
                via[g] = -1
                buf = _push(buf, cnt, b, g)
                pending += 1
        k = cnt[b]
        cnt[b] = 0
        pending -= k
        while k > 0:
            k -= 1
            # the bucket pops from its end: the neurons to come lie below k (written out, as in
            # kernels.spread: a shared inlined helper measured far slower)
            if ahead > 0:
                if k >= 3 * ahead:
                    prefetch(indptr, buf[b, k - 3 * ahead])
                if k >= 2 * ahead:
                    a = indptr[buf[b, k - 2 * ahead]]
                    prefetch(indices, a)
                    prefetch(delay, a)
                if k >= ahead:
                    u = buf[b, k - ahead]
                    prefetch(dist, u)
                    a = indptr[u]
                    if a < indptr[u + 1]:
                        prefetch(dist, indices[a])
            v = buf[b, k]
            if dist[v] != cur:
                continue  # stale: v arrived earlier by another path
            if is_target[v]:
                return 0, v, nt
            for q in range(indptr[v], indptr[v + 1]):
                i = indices[q]
                if not no_block and blocked[i]:
                    continue
                nd = cur + delay[q]
                if nd < dist[i]:
                    if nd > limit:
                        cut = True  # an arrival that would improve, but too late (max_waves, not no_path)
                        continue
                    if dist[i] == UNREACHED:
                        touched[nt] = i
                        nt += 1
                    dist[i] = nd
                    via[i] = v
                    buf = _push(buf, cnt, nd % ring, i)
                    pending += 1
        cur += 1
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
    """Restore dist to UNREACHED and via to -1 on the touched neurons."""
    for k in range(nt):
        i = touched[k]
        dist[i] = UNREACHED
        via[i] = -1
