"""Growth (issue 11 item 5; E10): the arm's forearm grows after learning, babbling goes on with
online bundle learning, and eq. 1's decay tau_D is what the paper says lets the bundles adapt
("to allow these connections to adapt to changes in body dynamics (e.g., due to growth)").

Pure pieces, no files: the grown body's babbling in a given Sim, the model re-integrated with
another tau_D on the same neurons and autoencoder, one planner reach per test goal executed in a
Sim, and the recovery rule. services/evaluator/growth.py runs the experiment with them.

What eq. 1's decay can do here, read from the code before any measurement: a synapse decays by
exp(-dt / tau_D) between its co-activations and is stored as float32, so it leaves B only when
that factor falls below float32's smallest value, after about 103 tau_D seconds of babbling
without it (``PRUNE_TAU``); until then the default planner's wavefront still crosses it, and the
weights only break ties between successors at the same wave (README, weighted mode). A
tau_D much longer than the babbling (the configured 1e6 s against about 2.7 s an episode)
changes neither.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from reach.shared.babbling import babble
from reach.shared.body import features, kinematics
from reach.shared.config import Config, override
from reach.shared.evaluation import scoring
from reach.shared.learning.dataset import Dataset
from reach.shared.learning.learn import online_update
from reach.shared.learning.model import Model

# ln(float32's smallest subnormal, 1.4e-45) = -103.3: a synapse decayed by more than this many
# tau_D leaves B (bundles.accumulate keeps values > 0 after the cast to float32)
PRUNE_TAU = 103.3


def grown(cfg: Config, forearm_scale: float) -> Config:
    """cfg with the forearm ``forearm_scale`` times the Meka's (robot.forearm_scale)."""
    return override(cfg, [f"robot.forearm_scale={forearm_scale!r}"])


def with_tau(cfg: Config, tau_D: float) -> Config:
    """cfg with eq. 1's decay time constant tau_D (s of babbling time; inf: no decay)."""
    return dataclasses.replace(cfg, bundle=dataclasses.replace(cfg.bundle, tau_D=float(tau_D)))


def babble_batch(cfg: Config, sim, seed: int, ids: list[int], q_starts: np.ndarray) -> Dataset:
    """Training episodes ``ids`` of ``seed`` (the paper's strategy: episode i from start i % S of
    q_starts (S, 5) rad), planned by the oracle of cfg's body and executed in ``sim`` (a
    shared.body.sim.Sim of that body). Returns them as a Dataset, in id order."""
    specs = babble.episode_specs(cfg, seed, ids, q_starts, "train", "paper")
    samples, hand, lens = [], [], []
    for s in specs:
        ex = sim.execute(s.plan.cmd, start=s.q_start)
        samples.append(ex.samples)
        hand.append(ex.hand)
        lens.append(len(ex.samples))
    return Dataset(np.concatenate(samples), np.concatenate(hand), np.concatenate([[0], np.cumsum(lens)]).astype(np.int64),
                   np.array([s.start_id for s in specs], np.int32), np.array([s.goal for s in specs]),
                   np.array([s.plan.q_goal for s in specs]), np.full(len(specs), seed, np.int64),
                   np.array([s.episode_id for s in specs], np.int64), cfg.task.dt)


def rebundled(model: Model, train: Dataset, cfg: Config) -> Model:
    """The model's neurons and autoencoder with B integrated anew over ``train`` (the data it was
    learned from) by eq. 1 with cfg.bundle (its tau_D): what learning with that tau_D gives, for
    the same neurons (online_update from an empty B at clock 0; learn.online_update's docstring)."""
    n = model.n_neurons
    empty = dataclasses.replace(model, B=sp.csr_matrix((n, n), dtype=np.float32), clock=0.0)
    return online_update(empty, train, cfg)


def reaches(planner, cfg: Config, sim, goals: np.ndarray, q_starts: np.ndarray, exp: str, cond: str,
            method: str) -> list[dict]:
    """One default-mode plan (cfg.plan) per goal (n, 3) m from q_starts (n, 5) rad on ``planner``
    (a ReachPlanner), executed in ``sim``; the scoring records (shared/evaluation/scoring.py). The
    start hand of the overshoot measure is the hand of cfg's body (robot.forearm_scale)."""
    from reach.shared.planning.goals import Unreachable
    m = planner.model
    lo, hi = m.norm_lo[features.CMD_Q], m.norm_hi[features.CMD_Q]
    conf = dataclasses.replace(cfg.plan, mode="default")
    rows = []
    for k, (target, q0) in enumerate(zip(goals, q_starts)):
        try:
            p = planner.plan(conf, target=target, start_joints=q0)
        except Unreachable as e:
            rows.append(scoring.failed(method, exp, cond, k, target, str(e)))
            continue
        ex = sim.execute(p.commands, start=p.commands[0, :5])
        rows.append(scoring.score(method, exp, cond, k, target, q0, dict(hand=ex.hand, final_hand=ex.final_hand),
                                  p.planned_q, p.commands, lo, hi, cfg.task.dt,
                                  kinematics.fk_hand(q0, cfg.robot.forearm_scale), p.steps, p.path_latent,
                                  bool(p.reached), p.reason))
    return rows


def map_hand_error_cm(model: Model, ds: Dataset, stride: int = 5) -> float:
    """Median distance (cm) between the hand the sim sensed and the decoded hand of the neuron
    that wins for that sample (every ``stride``-th row of ``ds``): how well the fixed
    autoencoder and neurons can represent what this body sees; the goal image of a target rests
    on those decoded hands."""
    from reach.shared.body import arm
    from reach.shared.learning.learn import decode_neurons, encode_states, neural_map
    rows = np.arange(0, len(ds.samples), stride)
    idx, _ = neural_map(model).firing(encode_states(model, ds.samples[rows]), 1)
    hand = arm.head_to_chest(decode_neurons(model, idx[:, 0])[:, features.VISION])
    return float(100.0 * np.median(np.linalg.norm(hand - ds.hand[rows], axis=1)))


def median_cm(rows: list[dict]) -> float:
    """Median end distance (cm) of scoring records; a failed plan (no distance) counts as inf."""
    d = [r["distance_m"] if r.get("distance_m") is not None else np.inf for r in rows]
    return float(100.0 * np.median(d)) if d else float("nan")


def recovery(episodes: list[int], medians: list[float], before: float, tolerance: float) -> int | None:
    """The recovery rule: the episodes since growth of the first checkpoint (in order; 0 = just
    grown) whose median distance is within ``tolerance`` (a fraction) of the median ``before``
    growth, i.e. <= (1 + tolerance) before; None when no checkpoint gets there."""
    for n, m in zip(episodes, medians):
        if m <= (1.0 + tolerance) * before:
            return int(n)
    return None
