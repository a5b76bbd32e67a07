"""The start and the goal as images on the map (the paper's discussion: states as groups of
neurons; III-B's "image of completion")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.planning.sparse import as_idx


@dataclass(frozen=True, kw_only=True, eq=False)
class StartImage:
    """Where a plan starts: neurons (k,) int64, in order of preference (nearest the sensed state
    first); a single neuron is the paper's start. A mode decides how it uses a longer image
    (default mode: spreading stops at the first wave that reaches any of the first
    plan.start_group of them).

    q: (5,) rad, the sensed joint positions the image was made of (None: not known), for a mode
    that enters the map by a direct move when no path leaves the image (shared/planning/entry.py).
    """

    neurons: np.ndarray
    q: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "neurons", as_idx(self.neurons))
        if self.q is not None:
            object.__setattr__(self, "q", np.asarray(self.q, np.float64).ravel())

    @classmethod
    def of(cls, neurons: int | np.ndarray, q: np.ndarray | None = None) -> "StartImage":
        """A start image from a neuron index or indices (k,) (and the sensed joints q (5,) rad)."""
        return cls(neurons=neurons, q=q)


@dataclass(frozen=True, kw_only=True, eq=False)
class GoalImage:
    """The goal group: neurons (k,) int64 and how strongly each one is the goal.

    seed_waves: (k,) int64, the wave at which each goal neuron starts firing (default mode's
        latency code: 0 = at once; nearer the target = earlier).
    gamma: (k,) float64, the goal activity of eq. 3 (faithful mode; 1 - d / radius for a target).
    A mode reads the one it plans with; either may be None.
    target: (3,) m, chest frame, when the image was made for a Cartesian target (None: a goal
        state); radius: m, the radius of that image.
    inhibited: (N,) bool over the map, the neurons an obstacle inhibits (shared/planning/
        inhibition.py), for a mode that plans around obstacles; None: no obstacle.
    entry_inhibited: (N,) bool, the neurons whose posture a direct move into the map must keep
        clear of (shared/planning/entry.py; the planner puts the mask of the largest clearance it
        tries there); None: ``inhibited``.
    """

    neurons: np.ndarray
    seed_waves: np.ndarray | None = None
    gamma: np.ndarray | None = None
    target: np.ndarray | None = None
    radius: float | None = None
    inhibited: np.ndarray | None = None
    entry_inhibited: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "neurons", as_idx(self.neurons))
        if self.inhibited is not None:
            m = np.asarray(self.inhibited, bool)
            # the planner's cached (N,) mask itself, not a view: PlanGraph.gathered keeps the mask
            # gathered onto the compact map per mask object, and a new view would miss it every plan
            object.__setattr__(self, "inhibited", m if m.ndim == 1 else m.ravel())
        if self.seed_waves is not None:
            object.__setattr__(self, "seed_waves", as_idx(self.seed_waves))
        if self.gamma is not None:
            object.__setattr__(self, "gamma", np.asarray(self.gamma, np.float64).ravel())
        if self.target is not None:
            object.__setattr__(self, "target", np.asarray(self.target, np.float64))

    @classmethod
    def seeded(cls, neurons: int | np.ndarray, seed_waves: np.ndarray | None = None, **kw) -> "GoalImage":
        """Goal neurons with their seed waves (zeros when None)."""
        idx = as_idx(neurons)
        return cls(neurons=idx, seed_waves=np.zeros(idx.size, np.int64) if seed_waves is None else seed_waves, **kw)

    @classmethod
    def graded(cls, neurons: int | np.ndarray, gamma: np.ndarray | None = None, **kw) -> "GoalImage":
        """Goal neurons with their goal activity gamma (ones when None)."""
        idx = as_idx(neurons)
        return cls(neurons=idx, gamma=np.ones(idx.size) if gamma is None else gamma, **kw)
