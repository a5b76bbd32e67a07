"""Pass 2 (paper V-B, eq. 4 and 5): the neural map, one set of RBF neurons for B, F and C.

Coordinates:
- ``Z`` (N, d): autoencoder codes in A' (tanh, so in [-1, 1]^d).
- ``U`` (N, d) = ``Z * scale``: unit-ball coordinates; with ``default_scale(d, margin) =
  margin / sqrt(d)`` the whole cube [-1, 1]^d lands inside the ball of radius ``margin`` < 1.
- ``X`` (N, d + 1) = ``augment(U)``: the pseudo-feature of eq. 4 in column 0,
  X_0 = sqrt(1 - |U|^2), so every row has unit norm.

Neurons: centres ``C`` (M, d) in U coordinates on the grid of spacing ``res`` (eq. 5), and the
weight matrix ``W = augment(C)`` (M, d + 1), unit rows. A neuron's activity for an input x is
``W_i . x``; for unit vectors |W_i - x|^2 = 2 - 2 W_i . x, so the most active neurons are exactly
the nearest ones in the augmented space and a k-d tree over W finds them (``NeuralMap.firing``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# Centres with norm >= 1 are pulled onto this radius (eq. 4 needs |C| < 1).
_INSIDE = 1.0 - 1e-6


def default_scale(d: int, margin: float) -> float:
    """Scale z -> u so that [-1, 1]^d lies within the ball of radius ``margin``: margin / sqrt(d)."""
    return float(margin) / float(np.sqrt(d))


def to_unit(Z: np.ndarray, scale: float) -> np.ndarray:
    """Codes Z (N, d) -> unit-ball coordinates U = Z * scale (N, d), float64."""
    return np.asarray(Z, np.float64) * float(scale)


def augment(U: np.ndarray) -> np.ndarray:
    """Eq. 4: U (N, d) -> X (N, d + 1) with X_0 = sqrt(1 - |U|^2) and X_1: = U; |X| = 1.

    Rows with |U| >= 1 are first scaled onto the unit sphere (X_0 = 0). 1-D input (d,) gives (d + 1,).
    """
    U = np.asarray(U, np.float64)
    one = U.ndim == 1
    U = np.atleast_2d(U)
    n2 = np.einsum("ij,ij->i", U, U)
    big = n2 > 1.0
    if big.any():
        U = U.copy()
        U[big] /= np.sqrt(n2[big])[:, None]
        n2 = np.where(big, 1.0, n2)
    X = np.empty((U.shape[0], U.shape[1] + 1), np.float64)
    X[:, 0] = np.sqrt(np.maximum(0.0, 1.0 - n2))
    X[:, 1:] = U
    return X[0] if one else X


def consecutive_pairs(episode_of_row: np.ndarray) -> np.ndarray:
    """Rows k (K,) such that k and k + 1 belong to the same episode (rows are in time order)."""
    e = np.asarray(episode_of_row)
    return np.flatnonzero(e[1:] == e[:-1])


def med_res(U: np.ndarray, episode_of_row: np.ndarray) -> np.ndarray:
    """Eq. 5 with the medRes Resolution function: res_j = median |u_{k+1,j} - u_{k,j}| (d,).

    The median runs over every pair of consecutive points WITHIN an episode (never across two
    episodes), pairs of zero difference included (a still arm counts). If a feature's median is 0
    (more than half of its steps exactly still), the median of its non-zero steps is used; a
    feature that never moves gets resolution 1.0.
    """
    U = np.asarray(U, np.float64)
    k = consecutive_pairs(episode_of_row)
    if len(k) == 0:
        raise ValueError("med_res: no pair of consecutive points within an episode")
    D = np.abs(U[k + 1] - U[k])
    res = np.median(D, axis=0)
    for j in np.flatnonzero(res <= 0.0):  # rare guard, loops over features only
        nz = D[:, j][D[:, j] > 0]
        res[j] = np.median(nz) if len(nz) else 1.0
    return res


def grid_cells(U: np.ndarray, res: np.ndarray) -> np.ndarray:
    """The grid cell round(U / res) (N, d) int64 of every point."""
    return np.rint(np.asarray(U, np.float64) / np.asarray(res, np.float64)).astype(np.int64)


def _radix(lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """Row-major mixed-radix weights (d,) packing cells in [lo, hi] into one int64, or None."""
    span = (hi - lo + 1).astype(np.int64)
    if float(np.prod(span.astype(np.float64))) >= 2.0 ** 62:
        return None
    return np.cumprod(np.concatenate([[1], span[::-1][:-1]]))[::-1].astype(np.int64)


def _sorted_unique(keys: np.ndarray) -> np.ndarray:
    """np.unique for int64 keys by sort + mask (numpy 2.4's np.unique is ~30x slower here)."""
    k = np.sort(keys)
    if len(k):
        k = k[np.concatenate([[True], k[1:] != k[:-1]])]
    return k


def _pack(cells: np.ndarray, lo: np.ndarray, radix: np.ndarray) -> np.ndarray:
    key = np.zeros(len(cells), np.int64)
    for a in range(cells.shape[1]):  # loops over the d axes only (int64 matmul is slow in numpy)
        key += (cells[:, a] - lo[a]) * radix[a]
    return key


def _unpack(keys: np.ndarray, lo: np.ndarray, radix: np.ndarray) -> np.ndarray:
    out = np.empty((len(keys), len(radix)), np.int64)
    for a in range(len(radix)):
        out[:, a], keys = np.divmod(keys, radix[a])
    return out + lo


def unique_rows(cells: np.ndarray) -> np.ndarray:
    """np.unique(cells, axis=0) for integer rows (K, d), via one packed int64 key when it fits."""
    cells = np.asarray(cells, np.int64)
    if len(cells) == 0:
        return cells.reshape(0, cells.shape[1] if cells.ndim == 2 else 0)
    lo, hi = cells.min(axis=0), cells.max(axis=0)
    radix = _radix(lo, hi)
    if radix is None:
        return np.unique(cells, axis=0)
    return _unpack(_sorted_unique(_pack(cells, lo, radix)), lo, radix)


def neighbour_offsets(d: int, neighbours: int) -> np.ndarray:
    """(1 + 2 d neighbours, d) int64: the zero offset and +-1..neighbours along each axis."""
    steps = np.arange(1, neighbours + 1)
    eye = np.eye(d, dtype=np.int64)
    offs = [np.zeros((1, d), np.int64)]
    offs += [(s * eye) for s in steps] + [(-s * eye) for s in steps]
    return np.concatenate(offs)


def expand_cells(occupied: np.ndarray, neighbours: int) -> np.ndarray:
    """Occupied cells (K, d) plus their +-neighbours cells on each axis, deduplicated (M, d),
    sorted row-major. Packs each cell into one int64 key (key(c + o) = key(c) + key(o))."""
    occupied = np.asarray(occupied, np.int64)
    d = occupied.shape[1]
    offs = neighbour_offsets(d, neighbours)
    if len(occupied) == 0:
        return occupied.reshape(0, d)
    lo, hi = occupied.min(axis=0) - neighbours, occupied.max(axis=0) + neighbours
    radix = _radix(lo, hi)
    if radix is None:
        return unique_rows((occupied[:, None, :] + offs[None, :, :]).reshape(-1, d))
    base = _pack(occupied, lo, radix)
    step = offs @ radix  # (1 + 2 d nb,) tiny
    return _unpack(_sorted_unique((base[:, None] + step[None, :]).ravel()), lo, radix)


def centres_of(cells: np.ndarray, res: np.ndarray) -> np.ndarray:
    """Cell indices (M, d) -> centres cell * res (M, d) float64, any with norm >= 1 pulled inside."""
    C = np.asarray(cells, np.float64) * np.asarray(res, np.float64)
    n = np.linalg.norm(C, axis=1)
    out = n >= 1.0
    if out.any():
        C[out] *= (_INSIDE / n[out])[:, None]
    return C


def build_centres(U: np.ndarray, res: np.ndarray, neighbours: int) -> np.ndarray:
    """Paper V-B: every babbled point's grid cell and its +-``neighbours`` cells along each axis
    (2 d neighbours extra cells per point), deduplicated; centres C (M, d) = cell * res."""
    occupied = unique_rows(grid_cells(U, res))
    return centres_of(expand_cells(occupied, neighbours), res)


class NeuralMap:
    """The neurons: W (M, d + 1) float32 unit rows (eq. 4), with k-d trees for the top-phi search.

    ``workers``: threads for tree queries (scipy's cKDTree ``workers``; 1 on a 2-core machine).
    """

    def __init__(self, W: np.ndarray, workers: int = 1):
        self.W = np.ascontiguousarray(W, np.float32)
        self.workers = int(workers)
        self._tree: cKDTree | None = None
        self._conn: tuple[np.ndarray, cKDTree, np.ndarray] | None = None

    @classmethod
    def from_centres(cls, C: np.ndarray, workers: int = 1) -> "NeuralMap":
        return cls(augment(C).astype(np.float32), workers)

    @property
    def n(self) -> int:
        return int(self.W.shape[0])

    @property
    def tree(self) -> cKDTree:
        """cKDTree over all rows of W, built on first use."""
        if self._tree is None:
            self._tree = cKDTree(self.W, leafsize=16, balanced_tree=False, compact_nodes=False)
        return self._tree

    def activity(self, x: np.ndarray) -> np.ndarray:
        """Activities W @ x: x (d + 1,) -> (M,); X (n, d + 1) -> (n, M). Brute force."""
        x = np.asarray(x, np.float32)
        return self.W @ x if x.ndim == 1 else x @ self.W.T

    def _query(self, tree: cKDTree, X: np.ndarray, k: int, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.atleast_2d(np.asarray(X, np.float64))
        if k > tree.n:
            raise ValueError(f"asked for {k} neurons of a map with {tree.n}")
        _, idx = tree.query(X, k=k, workers=self.workers)
        idx = np.asarray(idx, np.int64).reshape(len(X), k)
        act = np.einsum("nkd,nd->nk", W[idx].astype(np.float64), X)
        # rank by activity itself (the tree ranks by distance; equal up to float rounding)
        o = np.argsort(-act, axis=1, kind="stable")
        return np.take_along_axis(idx, o, 1), np.take_along_axis(act, o, 1)

    def firing(self, X: np.ndarray, phi: int) -> tuple[np.ndarray, np.ndarray]:
        """find_firing_neurons of Alg. 1: the top-phi neurons by activity of each row of X.

        X (n, d + 1) unit rows -> idx (n, phi) int64, act (n, phi) float64, most active first
        (rank 0 = the bundle's centre).
        """
        return self._query(self.tree, X, phi, self.W)

    def nearest(self, X: np.ndarray, connected: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The most active neuron for each row of X (n, d + 1): idx (n,) int64 (global neuron
        indices), act (n,). With ``connected`` (sorted neuron indices) only those neurons compete
        (a second tree over W[connected], cached for the last ``connected`` array)."""
        if connected is None:
            idx, act = self.firing(X, 1)
            return idx[:, 0], act[:, 0]
        connected = np.asarray(connected, np.int64)
        if self._conn is None or not np.array_equal(self._conn[0], connected):
            Wc = self.W[connected]
            self._conn = (connected.copy(), cKDTree(Wc, leafsize=16, balanced_tree=False, compact_nodes=False), Wc)
        conn, tree, Wc = self._conn
        local, act = self._query(tree, X, 1, Wc)
        return conn[local[:, 0]], act[:, 0]
