"""Eq. 3 of the paper, the spreading activation beta of Alg. 2, one whole-map update at a time.

d beta / dt = eta_B (B beta + gamma)(1 - beta) - beta / tau_B. The explicit Euler step is the
literal one; the semi-implicit step has the same fixed point and cannot diverge (the explicit
step does on hubs, see docs/measurements/planning.md).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp


def spread_step(B: sp.spmatrix, beta: np.ndarray, gamma: np.ndarray, eta_B: float, tau_B: float) -> np.ndarray:
    """One explicit Euler step of eq. 3: beta + eta_B (B beta + gamma)(1 - beta) - beta / tau_B.

    B: (N, N) sparse; beta, gamma: (N,) dense. Returns a new (N,) array. Unstable where
    eta_B (B beta + gamma) > 2 (the linearisation's factor 1 - eta_B u - 1/tau_B leaves (-1, 1)).
    """
    drive = B @ beta + gamma  # eq. 3: B beta + gamma
    return beta + eta_B * drive * (1.0 - beta) - beta / tau_B


def spread_step_semi_implicit(B: sp.spmatrix, beta: np.ndarray, gamma: np.ndarray, eta_B: float,
                              tau_B: float) -> np.ndarray:
    """Eq. 3 with the loss terms taken at the new time (linearly implicit, same fixed point).

    beta' = beta + eta_B u (1 - beta') - beta' / tau_B with u = B beta + gamma, i.e.
    beta' = (beta + eta_B u) / (1 + eta_B u + 1 / tau_B): stays in [0, 1) for any eta_B, u >= 0.
    """
    drive = eta_B * (B @ beta + gamma)
    return (beta + drive) / (1.0 + drive + 1.0 / tau_B)


SCHEMES: dict[str, Callable[..., np.ndarray]] = {
    "explicit": spread_step,
    "semi_implicit": spread_step_semi_implicit,
}
