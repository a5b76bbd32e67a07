"""The evaluator's metrics (paper section VI): pure functions on numpy arrays, no I/O.

Units: metres, radians, seconds unless a name says otherwise (``*_cm``). Shapes: T samples of a
trajectory, 5 active joints, 3 Cartesian coordinates (chest frame: x forward, y left, z up).

The paper's two metrics:

- *End effector distance* ``||g - g~||`` between the target and the hand after the reach
  (:func:`end_effector_distance`).
- *Norm jerk* ``jerk = (1/f) sum_t ||a'''_t||`` over the points of a planned trajectory
  (:func:`norm_jerk`). The paper does not say which features, which scale or which time step;
  it reports 0.015 (lnrConnections) and 0.02 (parConnections), values that only make sense on
  normalised features with a unit step. Ours: the 5 joint-angle features, min-max normalised to
  [0, 1] with the model's normalisation (lo, hi), the third finite difference between
  consecutive samples (unit step, no division by dt^3), averaged over the f - 3 points where it
  is defined. :func:`physical_jerk` gives the same in rad/s^3 for a physical reading.

Further measures the paper's author used or that our design asks for: success rates within
1/2/5 cm, path length in the latent space A', overshoot past the target, robust summaries.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

# A jerk needs a third difference: fewer samples than this have no jerk (NaN), not a jerk of 0
# (a plan that never moved would otherwise score as the smoothest).
MIN_JERK_SAMPLES = 4
# Bootstrap intervals of medians (issue 10, defect 7): resamples and a fixed seed, so a report is
# reproducible to the last digit.
BOOTSTRAP_RESAMPLES = 1000
BOOTSTRAP_SEED = 0


def end_effector_distance(target: np.ndarray, final_hand: np.ndarray) -> float:
    """Euclidean distance ``||target - final_hand||`` in metres.

    target, final_hand: (3,) positions in metres in the same frame (the chest frame).
    """
    t = np.asarray(target, dtype=float).reshape(3)
    h = np.asarray(final_hand, dtype=float).reshape(3)
    return float(np.linalg.norm(t - h))


def _check_traj(q: np.ndarray, name: str = "q") -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    if q.ndim != 2:
        raise ValueError(f"{name}: expected shape (T, n_joints), got {q.shape}")
    return q


def _third_difference_norms(q: np.ndarray) -> np.ndarray:
    """||q[t+3] - 3 q[t+2] + 3 q[t+1] - q[t]|| for t = 0..T-4: shape (T-3,)."""
    return np.linalg.norm(np.diff(q, n=3, axis=0), axis=1)


def norm_jerk(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """The paper's norm jerk ``(1/f) sum_t ||a'''_t||`` of a joint-angle trajectory (unitless).

    Definition (what makes it comparable with the paper's 0.015 / 0.02):

    1. normalise each joint angle to [0, 1] with the model's min-max normalisation of the
       commanded joint positions: ``x = (q - lo) / (hi - lo)``;
    2. take the third finite difference between consecutive samples with a unit step:
       ``d_t = x[t+3] - 3 x[t+2] + 3 x[t+1] - x[t]`` (no division by dt^3);
    3. average the Euclidean norm ``||d_t||`` (over the 5 joints) over the f - 3 points where
       it is defined.

    q: (T, 5) joint angles in rad (commanded or measured). lo, hi: (5,) in rad, hi > lo.
    Returns NaN for trajectories shorter than MIN_JERK_SAMPLES (4) samples: no jerk is defined,
    and 0 would score a reach that never moved as the smoothest. A constant-velocity or constant-
    acceleration trajectory has norm jerk 0; ``x(t) = t^3`` (unit step) has 6 at every point.
    """
    q = _check_traj(q)
    lo = np.broadcast_to(np.asarray(lo, dtype=float), q.shape[1:])
    hi = np.broadcast_to(np.asarray(hi, dtype=float), q.shape[1:])
    span = hi - lo
    if np.any(~np.isfinite(span)) or np.any(span <= 0):
        raise ValueError("norm_jerk: need hi > lo for every joint")
    if q.shape[0] < MIN_JERK_SAMPLES:
        return float("nan")
    return float(np.mean(_third_difference_norms((q - lo) / span)))


def physical_jerk(q: np.ndarray, dt: float) -> float:
    """Mean ``||d^3 q / dt^3||`` in rad/s^3 of a joint trajectory sampled every ``dt`` seconds.

    Third finite differences between consecutive samples divided by dt^3, norm over the joints,
    mean over the T - 3 points. q: (T, 5) in rad; dt > 0 in s. Shorter than 4 samples: NaN.
    """
    q = _check_traj(q)
    if not dt > 0:
        raise ValueError("physical_jerk: dt must be > 0")
    if q.shape[0] < MIN_JERK_SAMPLES:
        return float("nan")
    return float(np.mean(_third_difference_norms(q)) / dt**3)


def success_key(t: float) -> str:
    """The key of a threshold in :func:`success_rates`: 1.0 -> "success_1cm", 0.5 -> "success_0.5cm"."""
    return f"success_{float(t):g}cm"


def success_rates(distances: Sequence[float] | np.ndarray,
                  thresholds_cm: Iterable[float] = (1.0, 2.0, 5.0)) -> dict[str, float]:
    """Fraction of reaches whose end-effector distance is within each threshold.

    distances: (n,) in metres; NaN or None (a reach that produced no final position) counts as a
    failure, not as missing. thresholds_cm: in centimetres; ``d <= t / 100`` is a success.
    Returns ``{"success_1cm": 0.8, "success_2cm": ..., ...}`` with fractions in [0, 1];
    NaN for every key when ``distances`` is empty.
    """
    d = np.array([np.nan if v is None else v for v in np.ravel(np.asarray(distances, dtype=object))],
                 dtype=float)
    out = {}
    for t in thresholds_cm:
        out[success_key(t)] = float(np.mean(np.nan_to_num(d, nan=np.inf) <= t / 100.0)) if d.size else float("nan")
    return out


def path_length(Z: np.ndarray) -> float:
    """Sum of the step lengths ``sum_t ||Z[t+1] - Z[t]||`` of a path in the latent space A'.

    Z: (T, d) latent points (units of A', the autoencoder's code). T < 2 gives 0.0.
    """
    Z = _check_traj(Z, "Z")
    if Z.shape[0] < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(Z, axis=0), axis=1)))


def overshoot(hand: np.ndarray, start: np.ndarray, target: np.ndarray) -> float:
    """How far (m) the hand path goes beyond the target along the start -> target direction.

    With ``u = (target - start) / ||target - start||`` and ``L = ||target - start||``, the
    overshoot is ``max(0, max_t (hand_t - start) . u - L)``: 0 if the hand never passes the
    plane through the target perpendicular to the reach direction.
    hand: (T, 3) hand positions in m; start, target: (3,) in m. A degenerate reach
    (``L < 1e-9`` m) or an empty path gives 0.0.
    """
    hand = np.asarray(hand, dtype=float).reshape(-1, 3)
    s = np.asarray(start, dtype=float).reshape(3)
    g = np.asarray(target, dtype=float).reshape(3)
    L = float(np.linalg.norm(g - s))
    if L < 1e-9 or hand.shape[0] == 0:
        return 0.0
    proj = (hand - s) @ ((g - s) / L)
    return float(max(0.0, np.nanmax(proj) - L))


def summarize(values: Iterable[float | None]) -> dict[str, float]:
    """Robust summary of a sample, ignoring NaN and None.

    Returns mean, median, q1 (25th percentile), q3 (75th), p90, std (population, ddof=0),
    n (finite values counted) and n_nan (NaN, None or infinite values left out); the statistics
    are NaN when no finite value remains. Units: those of ``values``.
    """
    v = np.array([np.nan if x is None else x for x in values], dtype=float).ravel()
    finite = v[np.isfinite(v)]
    out = dict(n=int(finite.size), n_nan=int(v.size - finite.size))
    if finite.size == 0:
        out.update(mean=float("nan"), median=float("nan"), q1=float("nan"), q3=float("nan"),
                   p90=float("nan"), std=float("nan"))
        return out
    q1, med, q3, p90 = np.percentile(finite, [25, 50, 75, 90])
    out.update(mean=float(finite.mean()), median=float(med), q1=float(q1), q3=float(q3),
               p90=float(p90), std=float(finite.std()))
    return out


def bootstrap_median_ci(values: Iterable[float | None], level: float = 0.95,
                        resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """Percentile bootstrap interval (lo, hi) of the median of ``values`` (NaN and None left out),
    in their unit: ``resamples`` resamples with replacement drawn with numpy's default_rng(seed),
    the (1 - level) / 2 and (1 + level) / 2 quantiles of their medians. One value: (v, v); none:
    (NaN, NaN). 0 < level < 1."""
    if not 0 < level < 1:
        raise ValueError("bootstrap_median_ci: level must lie in (0, 1)")
    v = np.array([np.nan if x is None else x for x in values], dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan")
    if v.size == 1:
        return float(v[0]), float(v[0])
    rng = np.random.default_rng(seed)
    med = np.median(v[rng.integers(0, v.size, size=(int(resamples), v.size))], axis=1)
    lo, hi = np.quantile(med, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)
