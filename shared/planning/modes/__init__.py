"""The planning modes, keyed by plan.mode. A new mode is one module (a ``Mode``) and one line
in MODES."""

from __future__ import annotations

from reach.shared.config import PlanConf
from reach.shared.errors import BadRequest
from reach.shared.planning.graph import PlanGraph, as_graph
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.modes.base import Mode
from reach.shared.planning.modes.default import DefaultMode, plan_default
from reach.shared.planning.modes.faithful import FaithfulMode, plan_faithful
from reach.shared.planning.modes.faithful_group import FaithfulGroupMode
from reach.shared.planning.modes.weighted import WeightedMode, plan_weighted
from reach.shared.planning.result import PlanResult
from reach.shared.planning.scratch import Scratch

MODES: dict[str, Mode] = {
    "default": DefaultMode(),
    "faithful": FaithfulMode(),
    "faithful-group": FaithfulGroupMode(),
    "weighted": WeightedMode(),
}


def mode_of(name: str) -> Mode:
    """The registered mode ``name``; BadRequest (field plan.mode) for an unknown one."""
    try:
        return MODES[name]
    except (KeyError, TypeError):
        raise BadRequest(f"plan.mode: unknown mode {name!r} ({' | '.join(MODES)})", field="plan.mode") from None


def plan(B: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf, scratch: Scratch | None = None,
         record: bool = False) -> PlanResult:
    """One plan in the mode conf.mode (B: a PlanGraph or a bare (N, N) CSR matrix)."""
    return mode_of(conf.mode).plan(as_graph(B), start, goal, conf, scratch, record)


__all__ = ["MODES", "Mode", "DefaultMode", "FaithfulMode", "FaithfulGroupMode", "WeightedMode", "mode_of", "plan", "plan_default", "plan_faithful", "plan_weighted"]
