"""Pass 3 (paper V-C, Alg. 1, eq. 1 and 2): trajectory bundles in B, and F = B^T.

Index convention (shared/learning/model.py): B is post x pre. For consecutive points k, k + 1 of one
episode with firing sets n (at k) and m (at k + 1), Alg. 1 strengthens the synapse to the EARLIER
neuron i in n from the LATER neuron j in m: ``B[i, j]`` (eq. 1: B_ij grows with r_i(t) r_j(t + dt)).
An event is therefore (post = i, pre = j, w, t) with t the babbling time of point k + 1.

Eq. 1 as a sequence of events, exactly: between two events on a synapse it decays as
B <- B exp(-dt / tau_D); an event of weight w (calculate_weight of Alg. 1) applies
B <- B + eta_D w (1 - B), so B saturates at 1 (with eta_D w = 1 one event gives exactly 1.0).
At ``t_end`` every synapse is decayed to t_end; one whose weight is 0 in float32 (B's dtype: after
about 103 tau_D without an event) leaves B. The integration touches a synapse only at its own
events and once at the end (``accumulate``), never at every babbling step.

Babbling time: the caller passes t per sample; episodes follow one another, so sample s of
episode k sits at t = t0 + (offsets[k] + s) dt (``sample_times``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from reach.shared.config import BundleConf, choices

VARIANTS = choices(BundleConf, "variant")  # lnr | fix | par


class Events(NamedTuple):
    """Co-activations of consecutive points, one per synapse hit; all (E,) arrays."""

    post: np.ndarray  # int64, the earlier neuron i (row of B)
    pre: np.ndarray  # int64, the later neuron j (column of B)
    w: np.ndarray  # float64, calculate_weight (> 0)
    t: np.ndarray  # float64, babbling time of the later point, s


def sample_times(n_rows: int, dt: float, t0: float = 0.0) -> tuple[np.ndarray, float]:
    """Babbling time of every row of a Dataset (episodes back to back): t0 + row * dt (n_rows,),
    and the clock after the last sample, t0 + n_rows * dt (the t0 of the next batch)."""
    return t0 + np.arange(n_rows, dtype=np.float64) * dt, t0 + n_rows * dt


def calculate_weight(p: np.ndarray, q: np.ndarray, phi: int, variant: str) -> np.ndarray:
    """calculate_weight of Alg. 1 (paper V-C and the bundle-formation experiment of VI), vectorised
    over ranks p, q in 0..phi-1.

    p: rank of the earlier neuron in its top-phi set (0 = most active = the bundle's centre);
    q: rank of the later neuron. Returns w (broadcast shape) float64:
    - lnr: w = 1 - (p + q) / (2 phi), linearly decreasing from the centre (1 at p = q = 0);
    - fix: w = 1;
    - par: w = 1 - p / phi where p == q, else 0 (no synapse: parallel streams).
    For phi = 1 all three give 1.
    """
    p = np.asarray(p, np.float64)
    q = np.asarray(q, np.float64)
    if variant == "lnr":
        return 1.0 - (p + q) / (2.0 * phi)
    if variant == "fix":
        return np.ones(np.broadcast(p, q).shape)
    if variant == "par":
        return np.where(p == q, 1.0 - p / phi, 0.0)
    raise ValueError(f"unknown bundle variant {variant!r} ({'|'.join(VARIANTS)})")


def rank_pairs(phi: int, variant: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (p, q) rank pairs that can carry a synapse and their weights: (P,), (P,), (P,)."""
    p, q = (a.ravel() for a in np.meshgrid(np.arange(phi), np.arange(phi), indexing="ij"))
    w = calculate_weight(p, q, phi, variant)
    keep = w > 0
    return p[keep], q[keep], w[keep]


def bundle_events(firing_idx: np.ndarray, episode_of_row: np.ndarray, t: np.ndarray, phi: int,
                  variant: str) -> Events:
    """Alg. 1 for all episodes at once: every co-activation between consecutive points.

    firing_idx (N, >= phi) int: top-phi neurons of every row, most active first; episode_of_row
    (N,); t (N,) babbling time, s. Rows are in time order within an episode. Returns Events
    (post = earlier neuron i, pre = later neuron j), in time order, without self-loops (i == j)
    and zero weights.
    """
    idx = np.asarray(firing_idx, np.int64)[:, :phi]
    e = np.asarray(episode_of_row)
    t = np.asarray(t, np.float64)
    k = np.flatnonzero(e[1:] == e[:-1])  # point k and k + 1 are consecutive in one episode
    p, q, w = rank_pairs(phi, variant)
    post = idx[k][:, p]  # (K, P)
    pre = idx[k + 1][:, q]
    keep = post != pre
    return Events(post[keep], pre[keep], np.broadcast_to(w, post.shape)[keep],
                  np.broadcast_to(t[k + 1][:, None], post.shape)[keep])


def concat_events(parts: list[Events]) -> Events:
    return Events(*(np.concatenate([getattr(p, f) for p in parts]) for f in Events._fields))


def accumulate(events: Events | tuple, n: int, eta_D: float, tau_D: float, t_end: float,
               B0: sp.spmatrix | None = None, t0: float = 0.0,
               stats: dict[str, Any] | None = None) -> sp.csr_matrix:
    """Integrate eq. 1 exactly over the events; B (n, n) float32 csr at ``t_end``.

    events: (post, pre, w, t) arrays (Events). eta_D: learning rate; tau_D: decay time constant,
    s (np.inf: no decay). B0: the state at time t0 (online updates continue from it; every event
    must have t >= t0). Events on one synapse are applied in time order (ties in the order given).

    Method: sort events by (synapse, time); a synapse's r-th event is applied in round r, all
    synapses at once, so the Python loop runs max-hits times and the work is O(E log E).
    ``stats`` (optional dict) receives n_events, n_synapses_hit, max_hits.
    """
    post, pre, w, t = (np.asarray(a) for a in events)
    post = post.astype(np.int64, copy=False)
    pre = pre.astype(np.int64, copy=False)
    w = np.asarray(w, np.float64)
    t = np.asarray(t, np.float64)
    if len(t) and (t.min() < t0 or t.max() > t_end):
        raise ValueError(f"accumulate: event times {t.min()}..{t.max()} outside [t0={t0}, t_end={t_end}]")
    inv_tau = 0.0 if np.isinf(tau_D) else 1.0 / float(tau_D)
    key = post * n + pre
    order = np.lexsort((t, key))  # by synapse, then time; stable for ties
    key, w, t = key[order], w[order], t[order]
    E = len(key)
    first = np.ones(E, bool)
    first[1:] = key[1:] != key[:-1]
    g = np.cumsum(first) - 1  # synapse (group) of each event
    starts = np.flatnonzero(first)
    skeys = key[starts]  # (G,) sorted unique synapse keys
    G = len(skeys)
    rank = np.arange(E) - starts[g] if E else np.zeros(0, np.int64)

    state = np.zeros(G, np.float64)
    last = np.full(G, float(t0))
    if B0 is not None:
        B0 = sp.coo_matrix(B0)
        k0 = B0.row.astype(np.int64) * n + B0.col.astype(np.int64)
        v0 = B0.data.astype(np.float64)
        o0 = np.argsort(k0)
        k0, v0 = k0[o0], v0[o0]
        pos = np.searchsorted(skeys, k0)
        hit = (pos < G) & (skeys[np.minimum(pos, max(G - 1, 0))] == k0) if G else np.zeros(len(k0), bool)
        state[pos[hit]] = v0[hit]
        old_k, old_v = k0[~hit], v0[~hit]
    else:
        old_k, old_v = np.zeros(0, np.int64), np.zeros(0)

    # Round r applies every synapse's r-th event (vectorised over synapses).
    by_rank = np.argsort(rank, kind="stable")
    bounds = np.concatenate([[0], np.cumsum(np.bincount(rank))]) if E else np.zeros(1, np.int64)
    a = float(eta_D) * w
    for r in range(len(bounds) - 1):
        ev = by_rank[bounds[r]:bounds[r + 1]]
        gg = g[ev]
        s = state[gg] * np.exp(-(t[ev] - last[gg]) * inv_tau)  # eq. 1 decay since the last event
        state[gg] = s + a[ev] * (1.0 - s)  # eq. 1 growth, saturating at 1
        last[gg] = t[ev]
    state *= np.exp(-(t_end - last) * inv_tau)  # decay to t_end
    old_v = old_v * np.exp(-(t_end - t0) * inv_tau)

    keys = np.concatenate([skeys, old_k])
    vals = np.concatenate([state, old_v])
    if len(old_k):
        o = np.argsort(keys, kind="stable")
        keys, vals = keys[o], vals[o]
    vals = vals.astype(np.float32)  # B's dtype; a weight that decays below its range is no synapse (not a stored 0)
    keep = vals > 0
    keys, vals = keys[keep], vals[keep]
    rows, cols = np.divmod(keys, n)
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    if stats is not None:
        stats.update(n_events=int(E), n_synapses_hit=int(G), max_hits=int(len(bounds) - 1))
    idx_dtype = np.int32 if n < 2 ** 31 and len(keys) < 2 ** 31 else np.int64
    return sp.csr_matrix((vals, cols.astype(idx_dtype), indptr.astype(idx_dtype)),
                         shape=(n, n))


def F_of(B: sp.spmatrix) -> sp.csr_matrix:
    """Eq. 2: F = B^T (csr); F[r, n] > 0 iff n followed r during babbling."""
    return sp.csr_matrix(B.T)


def connected_neurons(B: sp.spmatrix) -> np.ndarray:
    """Sorted indices (Nc,) int64 of the neurons with any in- or out-synapse in B."""
    B = sp.csr_matrix(B)
    has = np.diff(B.indptr) > 0
    has |= np.bincount(B.indices, minlength=B.shape[1])[:B.shape[0]] > 0
    return np.flatnonzero(has).astype(np.int64)
