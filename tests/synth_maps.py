"""Synthetic trajectory-bundle maps shaped like the learned one (8 shared starts, minimum-jerk babbling with a mid-course excursion), for tests and
benchmarks of the planner without the learner.

Babbling in a d-dimensional latent space: starts and goals lie on an "arc" (a closed curve through
the space), every trajectory goes from one of ``n_starts`` fixed starts to a random goal on the
arc along a minimum-jerk profile with a random mid-course excursion (the babbler's via point),
40-80 samples. The neural map is the grid at per-feature medRes (the median |difference| of a
feature between consecutive samples, eq. 5); the phi firing neurons of a sample are its own cell
and its phi - 1 nearest face neighbours (the nearest grid centres); consecutive samples' firing
neurons are connected earlier -> later with lnr weights (Alg. 1), capped at 1 (eq. 1). As in the
learned map, the slow starts and ends of minimum-jerk profiles put many samples into the same cells:
the shared starts become hubs (hundreds of successors) and the ends have few successors. Isolated
neurons pad the map so that about 1 / pad of its neurons are connected (0.24 in the prototype).

Index convention as in shared/learning/model.py: B[i, j] > 0 iff neuron j fired right after neuron i.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


@dataclass
class SynthMap:
    B: sp.csr_matrix  # (N, N) float32, post x pre
    centres: np.ndarray  # (Nc, d) float64, cell centres of the connected neurons
    connected: np.ndarray  # (Nc,) int64, their neuron indices
    res: np.ndarray  # (d,) medRes per feature
    start_points: np.ndarray  # (n_starts, d)
    traj_start: np.ndarray  # (E,) int64, start index of each babbled trajectory
    tree: cKDTree  # over centres / res (unit cells)
    intrinsic: int = 3

    @property
    def n(self) -> int:
        return int(self.B.shape[0])

    def nearest(self, p: np.ndarray) -> np.ndarray:
        """(k,) int64: the connected neuron nearest each point p (k, d) (state_goal's rule)."""
        _, j = self.tree.query(np.atleast_2d(p) / self.res)
        return self.connected[np.asarray(j, np.int64)]


def _arc(theta: np.ndarray, d: int) -> np.ndarray:
    """(k, d) points of the arc at angles theta (k,): harmonics of theta on the d axes."""
    cols = []
    for a in range(d):
        h = a // 2 + 1
        f = np.cos if a % 2 == 0 else np.sin
        cols.append(f(h * theta) / h)
    return np.stack(cols, axis=1)


def _embed(k: int, d: int) -> np.ndarray:
    """(k, d) fixed orthonormal rows: the intrinsic k-dim motion space inside the d-dim latent space
    (the autoencoder's features are correlated: motor commands and proprioception nearly agree)."""
    q, _ = np.linalg.qr(np.random.default_rng(12345).normal(size=(d, k)))
    return q.T


def trajectories(n: int, rng: np.random.Generator, d: int = 6, n_starts: int = 8,
                 lengths: tuple[int, int] = (40, 80), via_sigma: float = 0.25, intrinsic: int = 3,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Babbled trajectories: (points (sum T, d), traj id (sum T,), start id (n,), start points (n_starts, d)).

    They vary in ``intrinsic`` dimensions, linearly embedded in the d latent dimensions."""
    E = _embed(intrinsic, d)
    th_s = np.linspace(-0.7, 0.79, n_starts)
    sid = rng.integers(0, n_starts, n)
    a = _arc(th_s, intrinsic)[sid] @ E
    b = _arc(rng.uniform(-0.7, 0.79, n), intrinsic) @ E
    v = (rng.normal(0, via_sigma, (n, intrinsic)) @ E) * (0.3 + np.linalg.norm(b - a, axis=1, keepdims=True))
    T = rng.integers(lengths[0], lengths[1] + 1, n)
    tid = np.repeat(np.arange(n), T)
    k = np.arange(T.sum()) - np.repeat(np.cumsum(T) - T, T)
    s = k / (T[tid] - 1.0)
    h = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum-jerk profile
    p = a[tid] + h[:, None] * (b - a)[tid] + (4 * s * (1 - s))[:, None] * v[tid]
    return p, tid, sid, _arc(th_s, intrinsic) @ E


def bundle_map(n_traj: int, seed: int = 0, d: int = 6, phi: int = 3, pad: float = 4.0,
               via_sigma: float = 0.25, intrinsic: int = 3) -> SynthMap:
    """Build the map of ``n_traj`` babbled trajectories (see the module docstring)."""
    rng = np.random.default_rng(seed)
    p, tid, sid, starts = trajectories(n_traj, rng, d, via_sigma=via_sigma, intrinsic=intrinsic)
    same = tid[1:] == tid[:-1]
    res = np.median(np.abs(np.diff(p, axis=0))[same], axis=0)  # medRes, eq. 5
    u = p / res
    cell = np.floor(u).astype(np.int64)
    frac = u - cell
    face = np.minimum(frac, 1 - frac)  # distance to the nearest face, per axis
    step = np.where(frac < 0.5, -1, 1)
    order = np.argsort(face, axis=1)[:, : phi - 1]
    cells = [cell]
    for r in range(phi - 1):  # the phi - 1 nearest face neighbours
        c = cell.copy()
        ax = order[:, r]
        c[np.arange(len(c)), ax] += step[np.arange(len(c)), ax]
        cells.append(c)
    allc = np.stack(cells, axis=1)  # (sum T, phi, d)
    lo = allc.reshape(-1, d).min(0)
    span = allc.reshape(-1, d).max(0) - lo + 1
    radix = np.concatenate([[1], np.cumprod(span[:-1])])
    key = ((allc - lo) * radix).sum(-1)  # (sum T, phi)
    ukey, nid = np.unique(key.ravel(), return_inverse=True)
    nid = nid.reshape(key.shape)
    nc = ukey.size
    # Alg. 1: consecutive samples' firing neurons, earlier i -> later j, lnr weights by rank.
    i = np.repeat(nid[:-1][same], phi, axis=1).ravel()
    j = np.tile(nid[1:][same], (1, phi)).ravel()
    ri = np.repeat(np.tile(np.arange(phi), (same.sum(), 1)), phi, axis=1).ravel()
    rj = np.tile(np.arange(phi), same.sum() * phi)
    w = 1.0 - (ri + rj) / (2.0 * phi)
    keep = i != j
    N = int(round(pad * nc))
    perm = rng.permutation(N)[:nc].astype(np.int64)  # connected neurons scattered over the index space
    B = sp.coo_matrix((w[keep], (perm[i[keep]], perm[j[keep]])), shape=(N, N)).tocsr()
    B.data = np.minimum(B.data, 1.0).astype(np.float32)  # saturation at 1 (eq. 1)
    # centres of the connected neurons: decode the keys
    rem = ukey.copy()
    cc = np.zeros((nc, d), np.int64)
    for a in range(d - 1, -1, -1):
        cc[:, a] = rem // radix[a]
        rem -= cc[:, a] * radix[a]
    centres = (cc + lo + 0.5) * res
    return SynthMap(B=B, centres=centres, connected=perm, res=res, start_points=starts,
                    traj_start=sid, tree=cKDTree(centres / res), intrinsic=intrinsic)


def held_out_tasks(m: SynthMap, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Held-out tasks (paper protocol): start = one of the fixed starts, goal = the end of a new
    babbled trajectory; both mapped to the nearest connected neuron. (start (n,), goal (n,))."""
    rng = np.random.default_rng(seed)
    d = m.centres.shape[1]
    p, tid, sid, starts = trajectories(n, rng, d, n_starts=len(m.start_points), intrinsic=m.intrinsic)
    last = np.cumsum(np.bincount(tid)) - 1
    return m.nearest(starts[sid]), m.nearest(p[last])


def sized_map(n_neurons: int, seed: int = 0) -> SynthMap:
    """A map of about n_neurons neurons (calibrates n_traj with one small trial)."""
    trial = bundle_map(200, seed)
    per_traj = trial.n / 200.0
    n_traj = max(20, int(round(n_neurons / per_traj)))
    m = bundle_map(n_traj, seed)
    if abs(m.n - n_neurons) > 0.15 * n_neurons:  # density changes overlap: one correction
        m = bundle_map(max(20, int(round(n_traj * n_neurons / m.n))), seed)
    return m
