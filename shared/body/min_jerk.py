"""The minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on normalised time tau in [0, 1].

s goes from 0 to 1 with zero velocity and acceleration at both ends; ds/dtau = 30 tau^2 (1 - tau)^2.
Two evaluation orders of the same polynomial, because floating point tells them apart in the last
bit and stored datasets and plans must stay bit-identical:

- ``profile``: factored (tau^3 (10 - 15 tau + 6 tau^2)); the oracle's trajectories (babbling data,
  the oracle baseline) use it;
- ``profile_expanded``: term by term; the planner's time law and ``reach sim-check`` use it.
"""

from __future__ import annotations

import numpy as np


def profile(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s(tau) and ds/dtau (dimensionless), both shaped like ``tau``; factored evaluation."""
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    return s, ds


def profile_expanded(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s(tau) and ds/dtau (dimensionless), both shaped like ``tau``; term-by-term evaluation."""
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = 30 * tau**2 - 60 * tau**3 + 30 * tau**4
    return s, ds
