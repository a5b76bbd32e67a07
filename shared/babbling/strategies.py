"""Babbling strategies: where each training episode starts (``babble.strategy``). Pure functions.

- ``paper``: the paper's protocol. Episode i starts from the babbled start ``i % n_starts`` (the
  fixed start, or the eight on the arc), so the map learns no way out of any other pose.
- ``chained``: no reset between reaches. Episodes come in chains of ``chain_length``: chain c holds
  episodes ``c L .. c L + L - 1``; its first episode starts from the babbled start ``c % n_starts``
  (the starts rotate over the chains as they rotate over the episodes in ``paper``), every next one
  where the previous episode's plan ends.
- ``random-start``: each episode starts from a random reachable pose near the workspace (see
  :func:`random_starts`).

Every strategy keeps episodes a pure function of (seed, id): a chained episode depends on (seed,
its chain), and planning an id plans its chain's earlier episodes too, so a resumed or parallel
run produces the same episodes in any order. "Where the previous episode ended" is its *planned*
end (the oracle plan's final joint configuration), not the sensed one: episodes are executed on
several sims in parallel and in any order, so the sensed end of episode i - 1 may not exist yet
when episode i runs; the sim tracks the plan's end within a few mrad, so the two barely differ.

An episode's ``start_id`` names the babbled start it derives from: paper, its start; chained, its
chain's first start; random-start, the babbled start its IK was seeded from.

Units: metres, radians. Joint vectors have the 5 active joints; q_starts (S, 5) rad are the
babbled start poses (``task.start_poses``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, TypeVar

import numpy as np

from reach.shared import config
from reach.shared.babbling import oracle, task
from reach.shared.config import Config
from reach.shared.errors import BadRequest

STRATEGIES: tuple[str, ...] = config.choices(config.BabbleConf, "strategy")
# Request fields (the babbler's run, `reach babble --strategy/--chain-length`) -> the keys they set.
FLAGS = {"strategy": "babble.strategy", "chain_length": "babble.chain_length", "curious_batch": "babble.curious_batch"}

# random-start: the hand of a start lies within this (m) of the arc's circle, radially and in height
# (the brief's +-10 cm: the neighbourhood that live reaches start from and end in).
START_SPREAD_M = 0.10
# Third entropy word of the random-start generator default_rng([seed, id, START_STREAM]): a stream of
# its own, so the goal and via draws of episode id (default_rng([seed, id])) stay those of paper.
START_STREAM = 1
_MAX_DRAWS = 100  # redraws of an unreachable random start point
_IK_TOL = 1e-4  # m, as for the goals


class _Planned(Protocol):
    @property
    def plan(self) -> oracle.OraclePlan: ...


S = TypeVar("S", bound=_Planned)
# The caller's planner: (ids, start_ids (n,), q0 (n, 5) rad) -> one spec per id, in that order.
PlanFn = Callable[[list[int], np.ndarray, np.ndarray], list[S]]


def check(strategy: str, chain_length: int, kind: str = "train") -> None:
    """BadRequest naming the field if ``strategy`` or ``chain_length`` is not allowed, or a strategy
    other than paper is asked for a test set (only training babbles with a strategy)."""
    if strategy not in STRATEGIES:
        raise BadRequest(f"strategy: unknown strategy {strategy!r} ({'|'.join(STRATEGIES)})", field="strategy")
    spec = config.specs(config.BabbleConf)["chain_length"]
    if isinstance(chain_length, bool) or not isinstance(chain_length, int):
        raise BadRequest(f"chain_length: expected an integer, got {chain_length!r}", field="chain_length")
    spec.check(chain_length, "chain_length")
    if kind != "train" and strategy != "paper":
        raise BadRequest(f"strategy: {strategy} is for training sets; {kind} sets start as the paper's",
                         field="strategy")


def check_pure(strategy: str) -> None:
    """BadRequest naming the field for a strategy whose episodes are not a pure function of (seed,
    id), so cannot all be planned up front: curious babbling learns between batches, and its run
    (services/babbler/curious.py; the babbler service serves it with curious_services.py) plans
    each batch's goals from what the model has learnt."""
    if strategy == "curious":
        raise BadRequest("strategy: curious babbling plans each batch after learning from the ones before: "
                         "run it with services/babbler/curious.py (`reach babble --strategy curious`)",
                         field="strategy")


def planned_end(plan: oracle.OraclePlan) -> np.ndarray:
    """(5,) rad: the joint configuration where ``plan`` ends (its last commanded position)."""
    return np.asarray(plan.cmd[-1, :oracle.N_J], dtype=float).copy()


def paper_starts(ids: Sequence[int], q_starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """start_ids (n,) = id % S and their poses (n, 5) rad."""
    start_ids = np.array([i % len(q_starts) for i in ids], dtype=int)
    return start_ids, q_starts[start_ids]


def chain_of(ids: Sequence[int] | np.ndarray, chain_length: int) -> tuple[np.ndarray, np.ndarray]:
    """Chain (n,) and position in it (n,) of episodes ``ids``: divmod(id, chain_length)."""
    c, p = np.divmod(np.asarray(ids, dtype=np.int64), int(chain_length))
    return c, p


def chained(ids: Sequence[int], q_starts: np.ndarray, chain_length: int, plan: PlanFn) -> list[S]:
    """The specs of episodes ``ids`` under ``chained`` (see the module docstring), in that order.

    Plans position by position over every chain involved (one vectorised ``plan`` call each): the
    chains' first episodes from the babbled starts, then each next one from its predecessor's
    :func:`planned_end`. Earlier episodes of a chain are planned (not returned) when only later
    ones are asked for, which makes the result independent of which ids are asked together.
    """
    ids = [int(i) for i in ids]
    if not ids:
        return []
    chains, pos = chain_of(ids, chain_length)
    last: dict[int, int] = {}  # chain -> the last position asked for
    for c, p in zip(chains.tolist(), pos.tolist()):
        last[c] = max(last.get(c, 0), p)
    order = sorted(last)
    head = np.array([c % len(q_starts) for c in order], dtype=int)  # each chain's babbled start
    ends = q_starts[head].copy()  # (chains, 5): where each chain's next episode starts
    wanted, found = set(ids), {}
    for p in range(max(last.values()) + 1):
        rows = [k for k, c in enumerate(order) if last[c] >= p]
        round_ids = [order[k] * chain_length + p for k in rows]
        specs = plan(round_ids, head[rows], ends[rows])
        for k, i, s in zip(rows, round_ids, specs):
            ends[k] = planned_end(s.plan)
            if i in wanted:
                found[i] = s
    return [found[i] for i in ids]


def random_starts(cfg: Config, seed: int, ids: Sequence[int],
                  q_starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """start_ids (n,) and random start poses (n, 5) rad of episodes ``ids`` under ``random-start``.

    Episode i draws from default_rng([seed, i, START_STREAM]) a hand point near the arc: an arc
    angle uniform over [arc_deg_min, arc_deg_max], a radial and a vertical offset uniform within
    +-START_SPREAD_M; its pose is the IK solution seeded from, and pulled towards, the babbled start
    nearest in arc angle (its start_id). A point the arm cannot reach is drawn again.

    Why a point in the workspace rather than a random perturbation of a babbled start in joint
    space: live reaches start where earlier ones ended, i.e. with the hand near the arc, and that
    is where the learned map needs ways out; a joint-space box around the starts would spend the
    babbling on hand positions no reach visits, or leave the neighbourhood the oracle plans in.
    The IK keeps every pose within the joint limits (by oracle.LIMIT_MARGIN).
    """
    ids = [int(i) for i in ids]
    t = cfg.task
    rngs = [np.random.default_rng([seed, i, START_STREAM]) for i in ids]
    start_degs = task.start_degs(cfg, len(q_starts))

    def draw(r: np.random.Generator) -> np.ndarray:
        deg, dr, dz = r.uniform(t.arc_deg_min, t.arc_deg_max), *r.uniform(-START_SPREAD_M, START_SPREAD_M, 2)
        a = np.deg2rad(deg)
        radius = t.arc_radius + dr
        return np.asarray(t.arc_centre, dtype=float) + np.array([radius * np.cos(a), radius * np.sin(a), dz])

    points = np.array([draw(r) for r in rngs]).reshape(-1, 3)
    q = np.zeros((len(ids), oracle.N_J))
    start_ids = np.zeros(len(ids), dtype=int)
    pending = np.arange(len(ids))
    for _ in range(_MAX_DRAWS):
        near = np.abs(task.arc_deg_of(cfg, points[pending])[:, None] - start_degs[None, :]).argmin(axis=1)
        seeds = q_starts[near]
        qk, err = oracle.ik_batch(points[pending], seeds, posture=seeds, forearm_scale=cfg.robot.forearm_scale)
        ok = err < _IK_TOL
        q[pending[ok]], start_ids[pending[ok]] = qk[ok], near[ok]
        pending = pending[~ok]
        if len(pending) == 0:
            break
        for k in pending:
            points[k] = draw(rngs[k])
    if len(pending):
        raise BadRequest(f"episodes {[ids[k] for k in pending]}: no reachable random start in {_MAX_DRAWS} draws",
                         code="ik_unreachable")
    return start_ids, q


def episodes(strategy: str, cfg: Config, seed: int, ids: Sequence[int], q_starts: np.ndarray,
             chain_length: int, plan: PlanFn) -> list[S]:
    """The specs of episodes ``ids`` (in that order) under ``strategy``; ``plan`` plans a batch from
    the given starts (paper: exactly today's protocol, the starts id % S)."""
    check(strategy, chain_length)
    ids = [int(i) for i in ids]
    if strategy == "chained":
        return chained(ids, q_starts, chain_length, plan)
    if strategy == "random-start":
        start_ids, q0 = random_starts(cfg, seed, ids, q_starts)
    else:
        start_ids, q0 = paper_starts(ids, q_starts)
    return plan(ids, start_ids, q0)
