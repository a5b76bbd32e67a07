"""The babbling curriculum as pure functions: which start, which goal, which trajectory.

Episode ``i`` of a run with seed ``s`` depends only on (s, i): its generator is
``np.random.default_rng([s, i])``. So a resumed or parallel run produces the same episodes in any
order, and a second run with the same seed reproduces the data (the sim is deterministic).
Start poses rotate: episode i starts from start ``i % n_starts`` (300 per start for 2400). That is
the ``paper`` strategy; training sets may start otherwise (``babble.strategy``: chained reaches, or
random starts near the arc), see shared/babbling/strategies.py.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from reach.shared.babbling import oracle, start_sets, strategies, task
from reach.shared.config import Config
from reach.shared.errors import BadRequest

# heldout: E6 starts; offarc: E6 goals (eval.off_arc_offsets), offarc5: 5 cm off (eval.off_arc5_offsets, issue 11);
# jittered, pushed: starts off the babbled ones (start_sets.py)
KINDS = ("train", "test", "heldout", "offarc", "offarc5", "jittered", "pushed")
OFF_ARC_KINDS = {"offarc": "off_arc_offsets", "offarc5": "off_arc5_offsets"}  # kind -> its EvalConf offsets


@dataclass
class EpisodeSpec:
    episode_id: int
    seed: int
    start_id: int  # the babbled start it starts from or derives from (strategies)
    q_start: np.ndarray  # (5,) rad
    goal: np.ndarray  # (3,) m, chest frame
    plan: oracle.OraclePlan


def start_poses(cfg: Config, n_starts: int) -> np.ndarray:
    """(n_starts, 5) joint configurations of the babbled starts (on the arc)."""
    return task.start_poses(cfg, n_starts)


def general_starts(cfg: Config, n_starts: int) -> np.ndarray:
    """E6: held-out start poses, midway (in arc angle) between the babbled ones."""
    degs = task.start_degs(cfg, n_starts)
    mids = (degs[:-1] + degs[1:]) / 2 if len(degs) > 1 else degs + 10.0
    return oracle.ik_batch(task.arc_points(cfg, mids), np.broadcast_to(task.start_poses(cfg, 1)[0], (len(mids), 5)),
                           posture=None)[0]


def off_arc_goal(cfg: Config, rng: np.random.Generator, kind: str = "offarc") -> np.ndarray:
    """E6: a goal (3,) m a few cm off the arc (above, below, inside or outside it): one of the
    kind's offsets (m; offarc: eval.off_arc_offsets, offarc5: eval.off_arc5_offsets), drawn from rng."""
    g = task.sample_goals(rng, cfg, 1)[0]
    offsets = getattr(cfg.eval, OFF_ARC_KINDS[kind])
    off = offsets[rng.integers(len(offsets))]
    direction = rng.integers(2)  # 0: vertical, 1: radial
    if direction == 0:
        return g + np.array([0.0, 0.0, off])
    radial = g - np.asarray(cfg.task.arc_centre)
    radial[2] = 0.0
    return g + off * radial / np.linalg.norm(radial)


def _draw_goal(cfg: Config, rng: np.random.Generator, kind: str) -> np.ndarray:
    return off_arc_goal(cfg, rng, kind) if kind in OFF_ARC_KINDS else task.sample_goals(rng, cfg, 1)[0]


def episode_specs(cfg: Config, seed: int, ids: list[int] | np.ndarray, q_starts: np.ndarray,
                  kind: str = "train", strategy: str = "paper", chain_length: int | None = None) -> list[EpisodeSpec]:
    """The plans of episodes ``ids`` (vectorised IK). train: random via points; test, heldout,
    offarc, offarc5, jittered, pushed: the oracle (no variation); offarc draws goals a few cm off the
    arc (E6), offarc5 5 cm off; the caller passes the held-out ``q_starts`` for heldout and jittered; jittered and
    pushed move each episode's start off its pose (start_sets.py).

    Each episode draws from its own generator default_rng([seed, id]): goals until IK reaches one,
    then (train) its via offsets, so the result does not depend on which ids are planned together.
    ``strategy`` (train only; chain_length None: babble.chain_length) chooses the starts.
    """
    ids = [int(i) for i in ids]
    chain_length = cfg.babble.chain_length if chain_length is None else chain_length
    strategies.check(strategy, chain_length, kind)
    return strategies.episodes(strategy, cfg, seed, ids, q_starts, chain_length,
                               lambda b, start_ids, q0: _plan(cfg, seed, b, start_ids, q0, kind))


def episodes_towards(cfg: Config, seed: int, ids: list[int], q_starts: np.ndarray,
                     draw: Callable[[int, np.random.Generator], np.ndarray]) -> list[EpisodeSpec]:
    """Training episodes ``ids`` from the paper's starts (id % S) towards goals the caller draws:
    ``draw(k, rng)`` -> (3,) m, the goal of the k-th id from that episode's generator (called again
    while IK cannot reach it). The curious babbler's episodes (services/babbler/curious.py)."""
    ids = [int(i) for i in ids]
    start_ids, q0 = strategies.paper_starts(ids, q_starts)
    return _plan(cfg, seed, ids, start_ids, q0, "train", draw)


def _plan(cfg: Config, seed: int, ids: list[int], start_ids: np.ndarray, q0: np.ndarray,
          kind: str, draw: Callable[[int, np.random.Generator], np.ndarray] | None = None) -> list[EpisodeSpec]:
    """The specs of episodes ``ids`` from the starts q0 (n, 5) rad (babbled start start_ids (n,));
    draw: the goal of the k-th id (None: the kind's goals)."""
    rngs = [np.random.default_rng([seed, i]) for i in ids]
    q0 = start_sets.perturb(cfg, kind, seed, ids, q0)  # jittered, pushed: off their poses
    if draw is None:
        def draw(k: int, rng: np.random.Generator) -> np.ndarray:
            return _draw_goal(cfg, rng, kind)
    goals = np.array([draw(k, r) for k, r in enumerate(rngs)]).reshape(-1, 3)
    q_goal = np.zeros((len(ids), 5))
    pending = np.arange(len(ids))
    for _ in range(100):  # redraw unreachable goals
        q, err = oracle.ik_batch(goals[pending], q0[pending], posture=q0[pending],
                                 forearm_scale=cfg.robot.forearm_scale)  # the body that babbles
        ok = err < 1e-4
        q_goal[pending[ok]] = q[ok]
        pending = pending[~ok]
        if len(pending) == 0:
            break
        for k in pending:
            goals[k] = draw(int(k), rngs[k])
    if len(pending):
        raise BadRequest(f"episodes {[ids[k] for k in pending]}: no reachable goal in 100 draws "
                         "(the task geometry leaves the arm's reach)", code="ik_unreachable")
    out = []
    for k, i in enumerate(ids):
        via = oracle.draw_via(rngs[k], cfg) if kind == "train" else np.zeros((1, 5))
        plan = oracle.plan_through(cfg, q0[k], goals[k], q_goal[k], via)
        out.append(EpisodeSpec(i, seed, int(start_ids[k]), q0[k], goals[k], plan))
    return out


def episode_spec(cfg: Config, seed: int, episode_id: int, q_starts: np.ndarray, kind: str = "train") -> EpisodeSpec:
    """The plan of one episode (see :func:`episode_specs`)."""
    return episode_specs(cfg, seed, [episode_id], q_starts, kind)[0]
