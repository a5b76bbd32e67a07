"""A learned forward model of the body: joints -> where the camera sees the body (issue 13).

The map predicts each neuron's body by decoding it (its hand; with ``ae.vision = "arm"`` also
elbow and wrist). What the arm executes at a neuron is that neuron's decoded *joints*, and the
decoder's body and the decoder's joints disagree: on E8's arm map of 2026-12-21 the decoded elbow,
wrist and hand lie 0.98 cm (median; p90 2.64, p99 5.14) from where forward kinematics puts them at
the decoded joints, and that error is most of what made planner-arm touch obstacles
(docs/benchmarks.md, section collision_causes_smooth_check: 37 of 43 reaches at a path neuron whose
decoded joints touch). A small network learned from the babbled samples alone (the measured joints
``q`` in, the body the camera saw out: no kinematics, no model of the arm) predicts the body at the
neuron's decoded commanded joints 0.105 cm from FK (median; p90 0.25, p99 0.59) on the same map
(docs/measurements/forward_model.md). ``ae.body_model = "forward"`` learns it and keeps its
prediction per connected neuron (Model.forward_body); ``plan.body_source = "forward"`` inhibits on
it (shared/planning/reach_planner.py). The decoder's body stays the default (the paper's map).

Pure: arrays in, arrays out (torch on the CPU, seeded: the same samples give the same weights).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from reach.shared.body import features
from reach.shared.learning.autoencoder import split_episodes
from reach.shared.learning.body_error import seen_points


@dataclass(frozen=True)
class ForwardConf:
    """The network and its training (the ae section's forward_* fields, shared/config.py)."""

    hidden: int = 128  # two tanh layers of this width
    updates: int = 10000  # Adam steps, cosine-annealed learning rate
    batch_size: int = 512
    lr: float = 3e-3
    seed: int = 0
    test_fraction: float = 0.1  # episodes held out to report the error on (not trained on)
    threads: int = 1


def _net(n_in: int, hidden: int, n_out: int) -> torch.nn.Sequential:
    return torch.nn.Sequential(torch.nn.Linear(n_in, hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, hidden),
                               torch.nn.Tanh(), torch.nn.Linear(hidden, n_out))


def fit(A: np.ndarray, episode_of_row: np.ndarray, vision: str,
        conf: ForwardConf = ForwardConf()) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Learn q -> the seen body from babbled states A (K, D) (D = 23, or 29 for vision "arm"),
    ``episode_of_row`` (K,) their episodes. Returns (state, report): state the network's weights and
    its input range as numpy arrays (``predict``'s), report the held-out episodes' error per point
    (cm: median, p99, max), the rows and the seconds."""
    t0 = time.perf_counter()
    torch.set_num_threads(max(1, conf.threads))
    A = np.asarray(A, np.float64)
    q = A[:, features.Q]
    seen = seen_points(A, vision)  # (K, P, 3) m, chest frame
    n_pts = seen.shape[1]
    episodes, ep_idx = np.unique(np.asarray(episode_of_row), return_inverse=True)
    _, _, te_e = split_episodes(len(episodes), 0.0, conf.test_fraction, conf.seed)
    test = np.isin(ep_idx, te_e)
    train = ~test if (~test).any() else np.ones(len(q), bool)
    lo, hi = q[train].min(0), q[train].max(0)
    span = np.where(hi > lo, hi - lo, 1.0)
    gen = torch.Generator().manual_seed(conf.seed)
    torch.manual_seed(conf.seed)
    net = _net(q.shape[1], conf.hidden, 3 * n_pts)
    X = torch.from_numpy(((q[train] - lo) / span * 2.0 - 1.0).astype(np.float32))
    Y = torch.from_numpy(seen[train].reshape(int(train.sum()), -1).astype(np.float32))
    opt = torch.optim.Adam(net.parameters(), lr=conf.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, conf.updates))
    bs = max(1, min(conf.batch_size, len(X)))
    for _ in range(conf.updates):
        idx = torch.randint(len(X), (bs,), generator=gen)
        loss = torch.nn.functional.mse_loss(net(X[idx]), Y[idx])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
    state = {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}
    state.update(q_lo=lo, q_span=span, hidden=np.array(conf.hidden), points=np.array(n_pts))
    report: dict[str, Any] = dict(updates=conf.updates, hidden=conf.hidden, rows_train=int(train.sum()),
                                  rows_test=int(test.sum()), seconds=time.perf_counter() - t0)
    if test.any():
        d = np.linalg.norm(predict(state, q[test]) - seen[test], axis=2)  # (k, P)
        report["test_error_cm"] = {s: [round(100 * float(v), 4) for v in f(d)] for s, f in
                                   (("median", lambda x: np.median(x, 0)), ("p99", lambda x: np.percentile(x, 99, 0)),
                                    ("max", lambda x: x.max(0)))}
    return state, report


def predict(state: dict[str, np.ndarray], q: np.ndarray) -> np.ndarray:
    """(k, P, 3) float64 m, chest frame: the body ``state`` (``fit``'s) predicts at joints q (k, 5) rad
    (P = 3: elbow, wrist, hand; 1: the hand)."""
    q = np.asarray(q, np.float64)
    if q.ndim != 2 or q.shape[1] != len(state["q_lo"]):
        raise ValueError(f"q must be (k, {len(state['q_lo'])}) rad, got {q.shape}")
    n_pts = int(state["points"])
    net = _net(q.shape[1], int(state["hidden"]), 3 * n_pts)
    net.load_state_dict({k: torch.from_numpy(np.asarray(v)) for k, v in state.items()
                         if k not in ("q_lo", "q_span", "hidden", "points")})
    x = ((q - state["q_lo"]) / state["q_span"] * 2.0 - 1.0).astype(np.float32)
    out = np.empty((len(q), 3 * n_pts), np.float64)
    with torch.no_grad():
        for s in range(0, len(q), 65536):  # bounded memory on maps of millions of neurons
            out[s:s + 65536] = net(torch.from_numpy(x[s:s + 65536])).numpy()
    return out.reshape(len(q), n_pts, 3)


def neuron_bodies(state: dict[str, np.ndarray], decoded: np.ndarray) -> np.ndarray:
    """(Nc, P, 3) float32 m: the body at each connected neuron's decoded commanded joints (what the
    arm is sent to there), decoded (Nc, D) in physical units (Model.decoded)."""
    return predict(state, np.asarray(decoded[:, features.CMD_Q], np.float64)).astype(np.float32)
