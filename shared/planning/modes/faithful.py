"""Faithful mode: Alg. 2 of the paper as written, eq. 3 spreading from beta = 0.

Every planning step runs K = ``spread_per_step`` explicit Euler updates of eq. 3 (the
pseudocode updates beta inside a loop over the neurons, i.e. it does not say how many whole-map
updates happen per step; K = 1, one synchronous update per step, is the default), then the
successors n of r with beta_n > 0 that are not refractory compete with chi_n = lambda beta_n +
F[r, n]; the argmax fires and turns refractory. It keeps the paper's failure modes: the explicit
step is unstable where eta_B (B beta + gamma) > 2 (hubs), beta saturates, the first move comes
late (beta reaches h hops from the goal after h + 1 updates, so the first move comes at step
ceil(hops / K) - 1, while a larger K drives the hubs over the stability limit sooner).
``scheme="semi_implicit"`` swaps in a stable step with the same fixed point. The figures are in
docs/measurements/planning.md (section faithful mode).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from reach.shared.config import PlanConf
from reach.shared.planning import goals
from reach.shared.planning.competition import choose
from reach.shared.planning.eq3 import SCHEMES
from reach.shared.planning.graph import PlanGraph, as_graph
from reach.shared.planning.images import GoalImage, StartImage
from reach.shared.planning.modes.base import Mode
from reach.shared.planning.result import PlanResult
from reach.shared.planning.scratch import Scratch
from reach.shared.planning.sparse import EMPTY, I64, submatrix
from reach.shared.planning.wavefront import Wavefront, path_exists


def plan_faithful(B: PlanGraph | sp.spmatrix, start: StartImage, goal: GoalImage, conf: PlanConf,
                  scratch: Scratch | None = None, record: bool = False, scheme: str = "explicit") -> PlanResult:
    """Alg. 2 as written (paper V-D), with eq. 3 integrated by ``scheme`` ("explicit" = literal).

    B: (N, N) CSR post x pre, or a PlanGraph. start: its first (most preferred) neuron is Alg. 2's
    start r. goal: the goal neurons (Alg. 2's ``r != goal``) and their activity gamma (k,), the
    image of completion. conf: eta_B, tau_B, lam, max_step, spread_per_step (K eq. 3 updates per
    step). scratch: a Scratch of N neurons (None: a new one).

    Exact restriction: after t updates beta is non-zero only within t - 1 hops (backwards along
    B) of a neuron with gamma > 0, so the state vector holds only the neurons within
    K * max_step hops of the goal and the matvecs run on that sub-matrix; the result is the same
    as on the whole map. beta is float64 (float32 underflows to 0 beyond ~40 hops at eta_B = 0.1,
    and Alg. 2's test is beta > 0).

    Departures from a bare transcription, none of which changes a path: the loop ends early
    when r can never move again ("stuck": no successor that is not refractory and within reach of
    the spreading), and when beta turns non-finite ("diverged": the explicit step blows up; guarded
    with np.errstate, not fixed). A failed plan is "no_path" when no directed path leads from
    start to the goal at all.
    """
    t0 = time.perf_counter()
    g = as_graph(B)
    step_fn = SCHEMES[scheme]
    K, max_step = int(conf.spread_per_step), int(conf.max_step)
    if K < 1:
        raise ValueError("spread_per_step must be >= 1")
    if start.neurons.size == 0:
        raise ValueError("empty start image")
    r0 = int(start.neurons[0])
    if not 0 <= r0 < g.n:
        raise ValueError(f"start neuron {r0} out of range 0..{g.n - 1}")
    if goal.gamma is None:
        raise ValueError("faithful mode needs the goal activity gamma")
    gi, gv = goal.neurons, goal.gamma
    if gi.size != gv.size or gi.size == 0:
        raise ValueError("gamma needs as many values as goal neurons, at least one")
    if scratch is None:
        scratch = Scratch(g.n)
    goal_arr = np.unique(gi)
    goal_set = set(goal_arr.tolist())
    src = gi[gv > 0]
    # The neurons whose beta can become non-zero within K * max_step updates (exact, see above).
    wf = Wavefront(g, src, np.zeros(src.size, I64), K * max_step, scratch) if src.size else None
    try:
        R = wf.run_all(K * max_step) if wf is not None else EMPTY
    finally:
        if wf is not None:
            wf.reset()
    Bs = submatrix(g.B, R)
    gam = np.zeros(R.size)
    np.add.at(gam, np.searchsorted(R, gi[gv > 0]), gv[gv > 0])
    beta = np.zeros(R.size)  # Alg. 2: beta <- 0 for all neurons

    def local(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions of neurons n in R and whether they are in R."""
        if R.size == 0:
            return np.zeros(n.size, I64), np.zeros(n.size, bool)
        p = np.minimum(np.searchsorted(R, n), R.size - 1)
        return p, R[p] == n

    def beta_of(n: np.ndarray) -> np.ndarray:
        p, inside = local(n)
        return np.where(inside, beta[p], 0.0)

    t1 = time.perf_counter()
    r, path, fired = r0, [r0], scratch.fired
    fired[r] = True  # Alg. 2: fired_neurons <- {r}
    steps, first, reason, updates = 0, -1, "", 0
    trace: list[tuple[int, np.ndarray, np.ndarray]] = []
    t_spread = 0.0
    try:
        with np.errstate(all="ignore"):
            while r not in goal_set and steps < max_step:
                ts = time.perf_counter()
                for _ in range(K):  # K eq. 3 updates per planning step
                    beta = step_fn(Bs, beta, gam, conf.eta_B, conf.tau_B)
                updates += K
                t_spread += time.perf_counter() - ts
                if record:
                    nz = np.flatnonzero(beta)
                    trace.append((steps, R[nz], beta[nz].copy()))
                if not np.isfinite(beta).all():
                    reason = "diverged"
                    break
                n, _ = choose(g, r, beta_of, fired, conf.lam)
                if n >= 0:  # max chi > 0: the winner fires and turns refractory
                    r = n
                    path.append(r)
                    fired[r] = True
                    if first < 0:
                        first = steps
                else:
                    succ, _ = g.successors(r)
                    _, inside = local(succ.astype(I64))
                    if not (inside & ~fired[succ]).any():
                        reason = "stuck"  # r can never move again
                        break
                steps += 1
    finally:
        fired[np.asarray(path, I64)] = False
    reached = r in goal_set
    if reached:
        reason = "goal"
    else:
        reason = reason or "max_step"
        if reason != "diverged" and not path_exists(g, r0, goal_arr, scratch):
            reason = "no_path"
    t2 = time.perf_counter()
    return PlanResult(reached=reached, neurons=np.asarray(path, I64), steps=steps,
                      first_move_step=first, first_move_update=K * (first + 1) if first >= 0 else -1,
                      reason=reason, mode=f"faithful/{scheme}", waves=updates, touched=int(R.size),
                      beta_trace=trace,
                      timing=dict(setup=t1 - t0, spread=t_spread, walk=t2 - t1 - t_spread, total=t2 - t0))


class FaithfulMode(Mode):
    """Alg. 2 as written, with the paper's setup: one start neuron (the connected neuron nearest
    the start state) and one goal neuron (the connected neuron whose decoded hand is nearest the
    target, gamma = 1); the plan ends when it fires that neuron; the decoded path is executed as
    it is. The graded goal group of earlier versions is the mode faithful-group."""

    name = "faithful"
    smooths = False

    def __init__(self, scheme: str = "explicit") -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"scheme: {' | '.join(SCHEMES)}")
        self.scheme = scheme

    def plan(self, graph: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf,
             scratch: Scratch | None = None, record: bool = False) -> PlanResult:
        return plan_faithful(graph, start, goal, conf, scratch, record, self.scheme)

    def start_image(self, planner, conf, joints, state) -> StartImage:
        return StartImage.of(planner.start_neuron(joints, state))

    def goal_image(self, planner, target, radius, conf) -> GoalImage:
        # the paper represents the goal by one neuron; radius only bounds reachability (the
        # planner raised Unreachable before when no learned hand lies near the target)
        return GoalImage.graded([goals.nearest_hand_neuron(planner.model, target, planner.tree_hand)],
                                target=target, radius=radius)

    def goal_at(self, neuron: int) -> GoalImage:
        return GoalImage.graded([neuron])
