"""Curiosity for babbling: goals where competence grows fastest (issue 11, ``curious``). Pure.

An interest model over a discretised goal space, after the competence-progress interest models of
Explauto (SAGG-RIAC; Baranes and Oudeyer 2013), on a fixed grid instead of adaptive splits:

- the goal space is the workspace around the arc in cylindrical coordinates about the arc's
  centre: arc angle (deg, the arc's range), radial offset from the arc's circle (m) and height
  offset from its plane (m), each in ``GoalSpace``'s range and cut into ``bins`` equal cells;
- the competence of a goal is measured with the current model before the arm babbles towards it:
  minus the distance (m) at which the planned reach ended, capped at ``cap_m``;
- a region's learning progress is the absolute change of its competence over its last ``window``
  goals: |mean of the newer half - mean of the older half| (0 until it has ``window`` of them);
- goals are drawn region by region, with probability ``eps`` uniformly over the regions and
  otherwise in proportion to their progress (uniformly while no region has progress yet), and
  uniformly within the region.

Units: metres, degrees for arc angles. Goals are (n, 3) chest-frame points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reach.shared.config import Config


@dataclass(frozen=True)
class GoalSpace:
    """The region grid: ranges of arc angle (deg), radial and height offsets (m), and the number of
    cells along each (angle, radial, height)."""

    deg: tuple[float, float]
    radial: tuple[float, float] = (-0.10, 0.10)
    height: tuple[float, float] = (-0.10, 0.10)
    bins: tuple[int, int, int] = (6, 2, 2)

    @classmethod
    def around_arc(cls, cfg: Config, bins: tuple[int, int, int] = (6, 2, 2), spread_m: float = 0.10) -> "GoalSpace":
        """The arc's angles and +-spread_m radially and in height."""
        return cls(deg=(cfg.task.arc_deg_min, cfg.task.arc_deg_max), radial=(-spread_m, spread_m),
                   height=(-spread_m, spread_m), bins=bins)

    @property
    def n_regions(self) -> int:
        return int(np.prod(self.bins))


def _edges(space: GoalSpace) -> list[np.ndarray]:
    return [np.linspace(lo, hi, n + 1) for (lo, hi), n in zip((space.deg, space.radial, space.height), space.bins)]


def coordinates(cfg: Config, goals: np.ndarray) -> np.ndarray:
    """(n, 3): arc angle (deg), radial offset (m), height offset (m) of chest-frame goals (n, 3)."""
    g = np.atleast_2d(np.asarray(goals, np.float64)) - np.asarray(cfg.task.arc_centre)
    return np.stack([np.degrees(np.arctan2(g[:, 1], g[:, 0])), np.hypot(g[:, 0], g[:, 1]) - cfg.task.arc_radius,
                     g[:, 2]], axis=1)


def region_of(space: GoalSpace, cfg: Config, goals: np.ndarray) -> np.ndarray:
    """(n,) int: the region of each goal (n, 3); goals outside the space go to the nearest cell."""
    c = coordinates(cfg, goals)
    idx = [np.clip(np.searchsorted(e, c[:, j], side="right") - 1, 0, len(e) - 2) for j, e in enumerate(_edges(space))]
    return np.ravel_multi_index(idx, space.bins)


def sample_in(space: GoalSpace, cfg: Config, rng: np.random.Generator, regions: np.ndarray) -> np.ndarray:
    """Goals (n, 3) m drawn uniformly within the given regions (n,) (uniform in angle, radial and
    height offset)."""
    cells = np.unravel_index(np.asarray(regions, np.int64), space.bins)
    c = [e[k] + rng.random(len(k)) * (e[k + 1] - e[k]) for e, k in zip(_edges(space), cells)]
    a = np.radians(c[0])
    r = cfg.task.arc_radius + c[1]
    centre = np.asarray(cfg.task.arc_centre, np.float64)
    return centre + np.stack([r * np.cos(a), r * np.sin(a), c[2]], axis=1)


def progress(competence: list[float] | np.ndarray, window: int) -> float:
    """Learning progress of one region: |mean(newer half) - mean(older half)| of its last
    ``window`` competences (in time order); 0 with fewer than ``window``."""
    c = np.asarray(competence, np.float64)[-window:]
    if c.size < window or window < 2:
        return 0.0
    h = window // 2
    return float(abs(c[h:].mean() - c[:h].mean()))


@dataclass
class Interest:
    """The interest model's state: every region's competences in time order."""

    space: GoalSpace
    window: int = 10
    eps: float = 0.2
    cap_m: float = 0.2
    competence: list[list[float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.competence:
            self.competence = [[] for _ in range(self.space.n_regions)]

    def record(self, regions: np.ndarray, distances_m: np.ndarray) -> None:
        """Add the competences of goals in ``regions`` (n,) reached to ``distances_m`` (n,) m."""
        for r, d in zip(np.asarray(regions, np.int64), np.asarray(distances_m, np.float64)):
            self.competence[int(r)].append(-min(float(d), self.cap_m))

    def progress(self) -> np.ndarray:
        """(R,) every region's learning progress."""
        return np.array([progress(c, self.window) for c in self.competence])

    def weights(self) -> np.ndarray:
        """(R,) the probability of drawing each region: eps uniform + (1 - eps) by progress
        (uniform while no region has any)."""
        p = self.progress()
        n = self.space.n_regions
        by_progress = p / p.sum() if p.sum() > 0 else np.full(n, 1.0 / n)
        return self.eps / n + (1.0 - self.eps) * by_progress

    def choose(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n,) regions drawn by ``weights``."""
        return rng.choice(self.space.n_regions, size=n, p=self.weights())

    def as_dict(self) -> dict:
        """Plain data: the record a curious run keeps of each batch."""
        return dict(window=self.window, eps=self.eps, cap_m=self.cap_m, bins=list(self.space.bins),
                    progress=self.progress().round(6).tolist(), weights=self.weights().round(6).tolist(),
                    counts=[len(c) for c in self.competence])
