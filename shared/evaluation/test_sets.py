"""The test sets of the evaluation: which held-out dataset and which start poses each condition of
an experiment is tested on. Pure; the evaluator's backend babbles the datasets.

Every experiment tests on held-out goals on the arc from the babbled starts ("on-arc", the
paper's protocol). E6 (variable "test_set") adds goals on the arc from held-out starts midway
between the babbled ones, and goals a few cm off the arc from the babbled starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.babbling import babble
from reach.shared.config import Config


@dataclass(frozen=True, kw_only=True)
class GoalSet:
    label: str  # the condition's label in the report
    kind: str  # the babbler's dataset kind ("test" | "heldout" | "offarc"), seeded with babble.test_seed
    held_out_starts: bool  # starts midway between the babbled ones (babble.general_starts)


ON_ARC = GoalSet(label="on-arc", kind="test", held_out_starts=False)
HELD_OUT_STARTS = GoalSet(label="held-out starts", kind="heldout", held_out_starts=True)
OFF_ARC = GoalSet(label="off-arc goals", kind="offarc", held_out_starts=False)


def for_variable(variable: str) -> tuple[GoalSet, ...]:
    """The test sets an experiment varying ``variable`` needs, in the order they are babbled."""
    return (ON_ARC, HELD_OUT_STARTS, OFF_ARC) if variable == "test_set" else (ON_ARC,)


def start_poses(cfg: Config, ts: GoalSet, n_starts: int) -> np.ndarray:
    """(n_starts or n_starts - 1, 5) rad: the start poses the test set's ``start_id`` indexes."""
    return babble.general_starts(cfg, n_starts) if ts.held_out_starts else babble.start_poses(cfg, n_starts)
