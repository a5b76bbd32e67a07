"""Faithful-group mode: Alg. 2 as faithful mode runs it, but towards a graded goal group instead
of the paper's single goal neuron: every connected neuron whose decoded hand lies within the goal
radius (>= 1 cm) of the target, with goal activity gamma_i = 1 - d_i / radius, and the plan ends
on any member. This was faithful mode before issue 10; it stays so the two can be compared.
"""

from __future__ import annotations

from reach.shared.planning import goals
from reach.shared.planning.images import GoalImage
from reach.shared.planning.modes.faithful import FaithfulMode


class FaithfulGroupMode(FaithfulMode):
    """Alg. 2 (plan_faithful) from the paper's start neuron to a graded goal group."""

    name = "faithful-group"

    def goal_image(self, planner, target, radius, conf) -> GoalImage:
        idx, gamma = goals.target_gamma(planner.model, target, radius, planner.tree_hand)
        return GoalImage(neurons=idx, gamma=gamma, target=target, radius=radius)
