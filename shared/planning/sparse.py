"""Sparse helpers for the planners: row gathers and sub-matrices with no Python loop over
neurons or synapses."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.sparse as sp

I64 = np.int64
EMPTY = np.zeros(0, I64)


def is_sorted(a: np.ndarray) -> bool:
    """Whether a (k,) is in ascending order (repeats allowed)."""
    return a.size < 2 or bool(np.all(a[1:] >= a[:-1]))


def as_idx(x: int | Sequence[int] | np.ndarray) -> np.ndarray:
    """Neuron indices as a flat (k,) int64 array."""
    return np.atleast_1d(np.asarray(x, dtype=I64)).ravel()


def row_positions(indptr: np.ndarray, rows: np.ndarray, ends: np.ndarray | None = None) -> np.ndarray:
    """(sum of row lengths,) positions into indices/data of the rows ``rows``, concatenated.

    indptr: (N + 1,) CSR pointers; ends: optionally indptr[1:] (saves the rows + 1 temporary).
    """
    starts = indptr[rows]
    lens = (indptr[1:] if ends is None else ends)[rows] - starts
    cs = np.cumsum(lens)
    total = int(cs[-1]) if cs.size else 0
    if total == 0:
        return EMPTY
    # position = arange + (row start - where the row begins in the output)
    return np.arange(total, dtype=I64) + np.repeat(starts - (cs - lens), lens)


def submatrix(B: sp.csr_matrix, R: np.ndarray) -> sp.csr_matrix:
    """B[R][:, R] for sorted unique R (m,), as an (m, m) float64 CSR, in O(nnz of the rows R)."""
    pos = row_positions(B.indptr, R)
    cols = B.indices[pos]
    lens = B.indptr[R + 1] - B.indptr[R]
    rowid = np.repeat(np.arange(R.size), lens)
    loc = np.searchsorted(R, cols)
    np.minimum(loc, R.size - 1, out=loc)
    keep = R[loc] == cols
    indptr = np.zeros(R.size + 1, I64)
    np.cumsum(np.bincount(rowid[keep], minlength=R.size), out=indptr[1:])
    return sp.csr_matrix((B.data[pos[keep]].astype(np.float64), loc[keep], indptr), shape=(R.size, R.size))
