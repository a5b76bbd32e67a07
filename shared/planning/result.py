"""What one plan on the map returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

# Why a plan ended: "goal" iff reached; "max_step": Alg. 2's step cap; "stuck": no candidate
# and none can come; "no_path": no directed path leads from the start into the goal group;
# "diverged": explicit eq. 3 blew up; "max_waves": default mode ran out of waves.
Reason = Literal["goal", "max_step", "stuck", "no_path", "diverged", "max_waves"]
REASONS: tuple[str, ...] = get_args(Reason)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlanResult:
    """One plan.

    neurons: (L,) int64, the fired neurons, start first (L - 1 moves).
    steps: planning steps run (faithful: Alg. 2's ``step``; default: moves of the walk).
    first_move_step: the step at which the first neuron fired (-1: never). Faithful: Alg. 2's
        step counter; default: 0 (the walk starts once spreading has reached the start).
    first_move_update: spreading updates run before the first move (faithful: K per step, eq. 3
        updates; default: wavefronts), the same unit for both modes (-1: never).
    reason: why it ended (Reason).
    mode: the mode's name ("default", "faithful/explicit", "faithful/semi_implicit", ...).
    waves: spreading updates run in all (faithful: eq. 3 updates; default: wavefronts).
    touched: neurons in the state vector (faithful: those within K * max_step hops of the goal;
        default: those the wavefront activated).
    beta_trace: when recorded, (step, idx (k,) int64, beta (k,) float64) per step (faithful: the
        non-zero beta after each step's updates; default: the neurons activated by each wave).
    timing: seconds, {"setup", "spread", "walk", "total"}.
    entry_rad: the plan entered the map by a direct move from the sensed joints to its first
        neuron (shared/planning/entry.py): that move's largest joint change, rad; None: it did not.
    reachable: default mode with plan.entry = nearest, when the wavefront died out or ran out of
        waves before reaching the start: the neurons it reached (m,) int64, in arrival order, which
        is the set entry.reachable spreads again for (the entry's candidates); None otherwise.
    """

    reached: bool
    neurons: np.ndarray
    steps: int
    first_move_step: int
    first_move_update: int
    reason: Reason
    mode: str
    waves: int = 0
    touched: int = 0
    beta_trace: list[tuple[int, np.ndarray, np.ndarray]] = field(default_factory=list)
    timing: dict[str, float] = field(default_factory=dict)
    entry_rad: float | None = None
    reachable: np.ndarray | None = None
