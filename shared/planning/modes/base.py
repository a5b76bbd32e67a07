"""What a planning mode is: one small protocol, so that the planner around it never asks which
mode it runs.

A mode plans on the prepared map (``plan``) and says what it needs from the planner around it:
its start image (``start_image``), its goal image (``goal_image`` for a Cartesian target,
``goal_at`` for a single goal neuron), whether its decoded path is smoothed before execution
(``smooths``) and what to do after a failed plan (``replan``). Subclass ``Mode`` to inherit the
defaults of the last two.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from reach.shared.config import PlanConf
from reach.shared.planning.graph import PlanGraph
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.result import PlanResult
from reach.shared.planning.scratch import Scratch

if TYPE_CHECKING:
    from reach.shared.planning.reach_planner import ReachPlanner


class Mode(Protocol):
    """A planning mode; ``name`` is its key in the registry (plan.mode)."""

    name: str
    smooths: bool = False  # the decoded joint path is smoothed before execution (with plan.smooth)
    inhibits: bool = False  # honours GoalImage.inhibited (plans around obstacles)

    def plan(self, graph: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf,
             scratch: Scratch | None = None, record: bool = False) -> PlanResult:
        """One plan on the map; scratch: a Scratch of graph.n neurons (None: a new one)."""
        ...

    def start_image(self, planner: "ReachPlanner", conf: PlanConf, joints: np.ndarray | None,
                    state: np.ndarray | None) -> StartImage:
        """The start image of joints (5,) rad or a motor-sensory state (23,) (one of them)."""
        ...

    def goal_image(self, planner: "ReachPlanner", target: np.ndarray, radius: float,
                   conf: PlanConf) -> GoalImage:
        """The image of completion of a Cartesian target (3,) m within radius m; raises
        goals.Unreachable when no connected neuron's hand lies within radius."""
        ...

    def goal_at(self, neuron: int) -> GoalImage:
        """The paper's goal: the single goal neuron ``neuron``."""
        ...

    def replan(self, planner: "ReachPlanner", result: PlanResult, start: StartImage, goal: GoalImage,
               conf: PlanConf, scratch: Scratch, record: bool) -> tuple[PlanResult, GoalImage]:
        """After ``result``: the plan to use and the goal image it used (default: as it is)."""
        return result, goal
