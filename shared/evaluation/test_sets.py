"""The test sets of the evaluation: which held-out dataset and which start poses each condition of
an experiment is tested on. Pure; the evaluator's backend babbles the datasets.

Every experiment tests on held-out goals on the arc from the babbled starts ("on-arc", the
paper's protocol) unless it names another set (E7b, E7c). E6 (variable "test_set") adds goals on
the arc from held-out starts midway between the babbled ones, and goals a few cm off the arc from
the babbled starts; E9 the held-out starts, jittered and pushed starts (shared/babbling/start_sets.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.babbling import babble, start_sets
from reach.shared.config import Config
from reach.shared.learning.dataset import Dataset


@dataclass(frozen=True, kw_only=True)
class GoalSet:
    label: str  # the condition's label in the report
    kind: str  # the babbler's dataset kind (babble.KINDS but train), seeded with babble.test_seed
    held_out_starts: bool  # starts midway between the babbled ones (babble.general_starts)


ON_ARC = GoalSet(label="on-arc", kind="test", held_out_starts=False)
HELD_OUT_STARTS = GoalSet(label="held-out starts", kind="heldout", held_out_starts=True)
OFF_ARC = GoalSet(label="off-arc goals", kind="offarc", held_out_starts=False)
# issue 11's goal "5 cm off the arc after curious babbling": not among E6's default three, run by its label
OFF_ARC_5 = GoalSet(label="off-arc goals 5 cm", kind="offarc5", held_out_starts=False)
# starts off every babbled one (shared/babbling/start_sets.py): each episode its own start pose
JITTERED_STARTS = GoalSet(label="jittered starts", kind="jittered", held_out_starts=True)
PUSHED_STARTS = GoalSet(label="pushed starts", kind="pushed", held_out_starts=False)
SETS = {ts.label: ts for ts in (ON_ARC, HELD_OUT_STARTS, OFF_ARC, OFF_ARC_5, JITTERED_STARTS, PUSHED_STARTS)}


def for_variable(variable: str, conditions: list[str] | None = None) -> tuple[GoalSet, ...]:
    """The test sets an experiment needs, in the order they are babbled: every condition's set
    when it varies ``test_set`` (``conditions``: their labels; None: E6's three), else on-arc."""
    if variable != "test_set":
        return (ON_ARC,)
    return tuple(SETS[c] for c in conditions) if conditions else (ON_ARC, HELD_OUT_STARTS, OFF_ARC)


def start_poses(cfg: Config, ts: GoalSet, n_starts: int) -> np.ndarray:
    """(n_starts or n_starts - 1, 5) rad: the start poses the test set's ``start_id`` indexes."""
    return babble.general_starts(cfg, n_starts) if ts.held_out_starts else babble.start_poses(cfg, n_starts)


def episode_starts(cfg: Config, ts: GoalSet, n_starts: int, test: Dataset) -> np.ndarray:
    """(E, 5) rad: the start pose of every episode of ``test``, a ``ts`` set (the pose its
    ``start_id`` indexes, moved as the babbler moved it for a perturbed kind)."""
    base = start_poses(cfg, ts, n_starts)[test.start_id]
    if ts.kind not in start_sets.PERTURBED:
        return base
    return np.vstack([start_sets.perturb(cfg, ts.kind, int(test.seed[k]), [int(test.episode_id[k])], base[k:k + 1])
                      for k in range(test.n_episodes)]).reshape(-1, base.shape[1])
