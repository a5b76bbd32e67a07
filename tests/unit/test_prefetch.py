"""The software prefetch (shared/planning/prefetch.py) changes no value: a kernel that prefetches
reads and writes what it would without (and its machine code holds the prefetch), and the
wavefront's spreading gives the same waves, queue and status whatever ``ahead`` is (0: no
prefetch), on random graphs with seeds, inhibited neurons, empty rows, frontiers shorter than
``ahead`` and a wave limit; weighted mode's search likewise along its buckets. The spreading runs compiled with bounds checks too: numba checks no
bounds otherwise, and a prefetch never faults, so a read past an array's end in the prefetching
code would go unnoticed by the values alone."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import scipy.sparse as sp

from reach.shared.planning import kernels, weighted_kernels
from reach.shared.planning.prefetch import prefetch


@numba.njit
def _sum_with_prefetch(a, idx):
    s = 0.0
    for i in idx:
        prefetch(a, i)  # including one past the end: a prefetch is only a hint
        if i < a.size:
            s += a[i]
    return s


@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.float64, np.bool_])
def test_a_prefetch_changes_no_value(dtype):
    rng = np.random.default_rng(3)
    a = (rng.random(1000) * 100).astype(dtype)
    before = a.copy()
    idx = np.concatenate([rng.integers(0, a.size, 500), [a.size]])
    want = 0.0
    for i in idx[:-1]:  # in the kernel's order
        want += float(a[i])
    assert _sum_with_prefetch(a, idx) == want
    assert np.array_equal(a, before)
    llvm_ir = "".join(_sum_with_prefetch.inspect_llvm().values())
    assert "llvm.prefetch" in llvm_ir  # the hint is emitted, not compiled away


_SPREAD_CHECKED = numba.njit(boundscheck=True)(kernels.spread.py_func)


def _graph(rng: np.random.Generator, n: int, deg: float) -> sp.csr_matrix:
    nnz = int(n * deg)
    B = sp.coo_matrix((np.ones(nnz), (rng.integers(0, n, nnz), rng.integers(0, n, nnz))), shape=(n, n)).tocsr()
    B.sum_duplicates()
    return B.T.tocsr()  # rows: predecessors, as the kernel reads B.T


def _run(P: sp.csr_matrix, seeds: np.ndarray, seed_w: np.ndarray, blocked: np.ndarray, targets: np.ndarray,
         limit: int, ahead: int, spread=kernels.spread) -> tuple:
    n = P.shape[0]
    wave, queue = np.full(n, -1, np.int32), np.zeros(n, np.int32)
    out = spread(P.indptr.astype(np.int64), P.indices.astype(np.int32), wave, queue, 0, 0, -1, seeds, seed_w,
                 0, blocked, targets, limit, -1, ahead)
    return tuple(int(x) for x in out), wave.tobytes(), queue[:out[2]].tobytes()


@pytest.mark.parametrize("seed", range(12))
def test_spreading_is_the_same_with_any_prefetch_distance(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 3000))
    P = _graph(rng, n, float(rng.uniform(0.5, 4.0)))
    assert (np.diff(P.indptr) == 0).any()  # neurons without predecessors: the prefetch's guard matters
    k = int(rng.integers(1, 6))
    seeds = np.sort(rng.choice(n, size=min(k, n), replace=False)).astype(np.int64)
    seed_w = np.sort(rng.integers(0, 4, seeds.size)).astype(np.int64)
    blocked = (rng.random(n) < 0.2) if seed % 2 else np.zeros(0, np.bool_)
    if blocked.size:
        blocked[seeds] = False
    targets = rng.choice(n, size=2).astype(np.int64) if seed % 3 else np.zeros(0, np.int64)
    limit = int(rng.integers(1, 50))
    want = _run(P, seeds, seed_w, blocked, targets, limit, 0)
    for ahead in (1, 3, kernels.AHEAD, 64):
        assert _run(P, seeds, seed_w, blocked, targets, limit, ahead) == want
        # an IndexError here would be a read past an array's end
        assert _run(P, seeds, seed_w, blocked, targets, limit, ahead, _SPREAD_CHECKED) == want


_WEIGHTED_CHECKED = numba.njit(boundscheck=True)(weighted_kernels.spread.py_func)


def _run_weighted(P: sp.csr_matrix, seeds: np.ndarray, ticks: np.ndarray, blocked: np.ndarray, mark: np.ndarray,
                  kappa: float, limit: int, ahead: int, spread=weighted_kernels.spread) -> tuple:
    K = weighted_kernels
    n = P.shape[0]
    dist, via, touched = np.full(n, K.UNREACHED, np.int32), np.full(n, -1, np.int32), np.zeros(n, np.int32)
    r = spread(P.indptr.astype(np.int64), P.indices.astype(np.int32), K.delays(P.data, kappa, 1.0 / P.data.max()),
               dist, via, touched, seeds, ticks, blocked, mark, limit, K.ring_size(kappa), ahead)
    t = touched[:r[2]]
    return tuple(int(x) for x in r), t.tobytes(), dist.tobytes(), via.tobytes()


@pytest.mark.parametrize("seed", range(8))
def test_weighted_spreading_is_the_same_with_any_prefetch_distance(seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(5, 3000))
    P = _graph(rng, n, float(rng.uniform(0.5, 4.0)))
    P.data = rng.uniform(0.05, 1.0, P.nnz)  # synapse strengths: the delays differ
    k = int(rng.integers(1, 6))
    seeds = np.sort(rng.choice(n, size=min(k, n), replace=False)).astype(np.int64)
    ticks = np.sort(rng.integers(0, 4, seeds.size)).astype(np.int64) * weighted_kernels.TICKS
    blocked = (rng.random(n) < 0.2) if seed % 2 else np.zeros(0, np.bool_)
    if blocked.size:
        blocked[seeds] = False
    mark = np.zeros(n, bool)
    if seed % 3:
        mark[rng.choice(n, size=2)] = True
    kappa = float(rng.choice([0.0, 1.0, 2.5]))
    limit = int(rng.integers(5, 200)) * weighted_kernels.TICKS
    want = _run_weighted(P, seeds, ticks, blocked, mark, kappa, limit, 0)
    for ahead in (1, 3, weighted_kernels.AHEAD, 64):
        assert _run_weighted(P, seeds, ticks, blocked, mark, kappa, limit, ahead) == want
        assert _run_weighted(P, seeds, ticks, blocked, mark, kappa, limit, ahead, _WEIGHTED_CHECKED) == want
