"""The connected neurons' decoded hands in a grid of cells, for the goal image's ball query.

Why: a target's goal image takes every connected neuron whose hand lies within a radius of it
(goals.target_goal). The k-d tree's ``query_ball_point`` answers with a Python list, which for the
wide goal image (3 cm, about 10,000 neurons around E8's obstacles) cost 2 ms per image with the
conversion and the sort, a fifth of such a plan (profiled: docs/measurements/planning.md). Here the
hands are sorted by cell once; a query scans, per column of cells the ball's bounding box meets,
one contiguous run of rows, keeps those within the radius, and sorts them. The rows are the
k-d tree's, neuron for neuron: the same squared distance (float64, x then y then z) against
radius squared that scipy's cKDTree compares (tests/unit/test_hand_grid.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import cKDTree

CELL_M = 0.01  # cell edge (m): a 3 cm ball scans 7 x 7 columns of 7 cells
MAX_CELLS = 4_000_000  # a map whose hands spread wider gets larger cells (32 MB of starts at most)


@numba.njit(cache=True, nogil=True)
def _ball(pts, lo, cell, dims, starts, order, x, y, z, r, out):
    """Rows of pts (N, 3) float64 within r of (x, y, z) (squared distances <= r * r), written to
    out in cell order; returns their count. starts (cells + 1,): the first position in ``order``
    of each cell (cells numbered (ix * dims[1] + iy) * dims[2] + iz)."""
    r2 = r * r
    lim = np.empty((3, 2), np.int64)
    c = (x, y, z)
    for k in range(3):
        a = int(np.floor((c[k] - r - lo[k]) / cell))
        b = int(np.floor((c[k] + r - lo[k]) / cell))
        lim[k, 0], lim[k, 1] = max(a, 0), min(b, dims[k] - 1)
        if lim[k, 0] > lim[k, 1]:
            return 0
    n = 0
    for ix in range(lim[0, 0], lim[0, 1] + 1):
        for iy in range(lim[1, 0], lim[1, 1] + 1):
            col = (ix * dims[1] + iy) * dims[2]
            for q in range(starts[col + lim[2, 0]], starts[col + lim[2, 1] + 1]):
                row = order[q]
                dx, dy, dz = pts[row, 0] - x, pts[row, 1] - y, pts[row, 2] - z
                if dx * dx + dy * dy + dz * dz <= r2:
                    out[n] = row
                    n += 1
    return n


@numba.njit(cache=True, nogil=True)
def _distances(pts, rows, x, y, z, out):
    """out[i] = |pts[rows[i]] - (x, y, z)| (m), as np.linalg.norm(pts[rows] - x, axis=1) computes it."""
    for i in range(rows.size):
        dx, dy, dz = pts[rows[i], 0] - x, pts[rows[i], 1] - y, pts[rows[i], 2] - z
        out[i] = np.sqrt(dx * dx + dy * dy + dz * dz)


# above this many rows, marking them on an (N,) array and reading it back beats sorting them
# (measured on 360,000 hands: 10,000 rows 326 us sorted, 87 us marked; 3,000 rows 54 against 57)
_MARK_ABOVE = 3000


@dataclass(frozen=True, eq=False)
class HandGrid:
    """The hands (N, 3) float64 m sorted by cell; ``tree`` the k-d tree on the same points (the
    nearest-neighbour queries stay on it). Build with ``HandGrid.of``."""

    tree: cKDTree
    pts: np.ndarray
    lo: np.ndarray
    dims: np.ndarray
    starts: np.ndarray
    order: np.ndarray
    cell: float = CELL_M

    @classmethod
    def of(cls, hands: np.ndarray, tree: cKDTree | None = None, cell: float = CELL_M) -> "HandGrid":
        """The grid of hands (N, 3) m (float64 as the tree holds them: with ``tree``, its own copy
        of them is used, not a second one). The cell grows past ``cell`` when the hands' bounding box
        would need more than MAX_CELLS."""
        pts = np.ascontiguousarray(hands, np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"hands: expected (N, 3), got {pts.shape}")
        if tree is not None and tree.data.shape == pts.shape and np.array_equal(tree.data, pts):
            pts = np.ascontiguousarray(tree.data)
        lo = pts.min(axis=0) if len(pts) else np.zeros(3)
        hi = pts.max(axis=0) if len(pts) else np.zeros(3)
        cell = max(float(cell), float(np.cbrt(np.prod(hi - lo + cell) / MAX_CELLS)))
        dims = (np.floor((hi - lo) / cell).astype(np.int64) + 1)
        while int(np.prod(dims)) > MAX_CELLS:  # the cube root's estimate, rounded up per axis, can be over
            cell *= 1.05
            dims = (np.floor((hi - lo) / cell).astype(np.int64) + 1)
        ijk = np.floor((pts - lo) / cell).astype(np.int64)
        key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
        order = np.argsort(key, kind="stable").astype(np.int64)
        starts = np.searchsorted(key[order], np.arange(int(np.prod(dims)) + 1)).astype(np.int64)
        return cls(tree=tree if tree is not None else cKDTree(pts), pts=pts, lo=lo, dims=dims, starts=starts,
                   order=order, cell=float(cell))

    def query(self, x: np.ndarray, *args, **kw):
        """The k-d tree's nearest-neighbour query (cKDTree.query)."""
        return self.tree.query(x, *args, **kw)

    def query_ball_point(self, x: np.ndarray, r: float) -> np.ndarray:
        """Rows (k,) int64, ascending, of the hands within r m of the point x (3,): the set
        cKDTree.query_ball_point gives."""
        x = np.asarray(x, np.float64).ravel()
        if x.shape != (3,) or not np.isfinite(x).all():
            raise ValueError(f"point must be 3 finite coordinates, got {x}")
        out = np.empty(len(self.pts), np.int64)
        n = _ball(self.pts, self.lo, self.cell, self.dims, self.starts, self.order, float(x[0]), float(x[1]),
                  float(x[2]), float(r), out)
        if n <= _MARK_ABOVE:
            return np.sort(out[:n])
        marked = np.zeros(len(self.pts), bool)
        marked[out[:n]] = True
        return np.flatnonzero(marked).astype(np.int64, copy=False)

    def ball(self, x: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows (k,) int64 ascending, their distances (k,) float64 m) of the hands within r m of x (3,)."""
        rows = self.query_ball_point(x, r)
        x = np.asarray(x, np.float64).ravel()
        d = np.empty(rows.size)
        _distances(self.pts, rows, float(x[0]), float(x[1]), float(x[2]), d)
        return rows, d
