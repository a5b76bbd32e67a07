"""Alg. 2's competition in map C: which successor of the current neuron fires next."""

from __future__ import annotations

from typing import Callable

import numpy as np

from reach.shared.planning.graph import PlanGraph


def choose(g: PlanGraph, r: int, beta_of: Callable[[np.ndarray], np.ndarray], fired: np.ndarray,
           lam: float, theta: float = 0.0) -> tuple[int, float]:
    """Alg. 2's competition in map C for the current neuron r.

    Candidates: successors n of r (F[r, n] = B[r, n] > 0) with beta_n > theta that are not
    refractory (fired (N,) bool); chi_n = lambda beta_n + F[r, n]; returns (argmax n, its beta),
    or (-1, 0.0) when there is no candidate (max chi = 0 in Alg. 2's terms). beta_of maps
    neurons (k,) to their beta (k,).
    """
    n, f = g.successors(r)
    if n.size == 0:
        return -1, 0.0
    b = beta_of(n)
    ok = (b > theta) & ~fired[n]
    if not ok.any():
        return -1, 0.0
    n, f, b = n[ok], f[ok], b[ok]
    k = int(np.argmax(lam * b + f))  # chi = lambda beta + F[r, n]; ties: the lowest index
    return int(n[k]), float(b[k])
