"""Planning (paper V-D): spreading activation and the competition on the bundle map B.

One concept per module:
  graph.py        PlanGraph: B and its transpose, and both on the compact map, prepared once, read-only
  scratch.py      Scratch, ScratchPool: the per-plan arrays (one per concurrent plan)
  eq3.py          eq. 3's explicit and semi-implicit steps
  wavefront.py    the latency-coded wavefront (default mode's spreading)
  weighted_kernels.py  spreading whose delays carry the weights (weighted mode)
  entry.py        entering the map from a start no bundle leaves
  competition.py  Alg. 2's competition chi = lambda beta + F[r, n]
  images.py       StartImage, GoalImage
  inhibition.py   obstacles in the map: inhibited neurons
  result.py       PlanResult, Reason
  modes/          the Mode protocol, one module per mode, the registry MODES (plan.mode)
  loop.py         ClosedLoop: default mode one step at a time (properties 3 and 4)
  goals.py        goal groups of a learned model (image of completion)
  time_law.py     smoothing and the minimum-jerk time law of a joint path
  time_law_kernels.py  its compiled kernels (bit-identical to the numpy code they replaced)
  reach_planner.py  ReachPlanner: a learned model's reaches end to end
  closed_loop.py  ClosedLoopReacher: the closed loop with a body
"""

from reach.shared.planning import inhibition
from reach.shared.planning.competition import choose
from reach.shared.planning.eq3 import SCHEMES, spread_step, spread_step_semi_implicit
from reach.shared.planning.graph import PlanGraph, as_graph
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.loop import ClosedLoop
from reach.shared.planning.modes import (MODES, DefaultMode, FaithfulMode, Mode, WeightedMode, mode_of, plan,
                                         plan_default, plan_faithful, plan_weighted)
from reach.shared.planning.result import REASONS, PlanResult, Reason
from reach.shared.planning.scratch import Scratch, ScratchPool
from reach.shared.planning.wavefront import Wavefront, path_exists

__all__ = ["choose", "SCHEMES", "spread_step", "spread_step_semi_implicit", "PlanGraph", "as_graph", "GoalImage",
           "StartImage", "ClosedLoop", "MODES", "DefaultMode", "FaithfulMode", "Mode", "WeightedMode", "mode_of", "plan",
           "plan_default", "plan_faithful", "plan_weighted", "REASONS", "PlanResult", "Reason", "Scratch", "ScratchPool", "Wavefront",
           "path_exists"]
