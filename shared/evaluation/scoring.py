"""Scoring a reach: from one executed (or failed) plan to the per-test metrics record of the
evaluation (paper section VI). Pure; no I/O.

The record (a dict, one per experiment, condition, method and test goal; results.jsonl holds one a
line): experiment, condition (its label, "phi=3"), method (``METHODS``), test (int), goal (3 floats,
m, chest frame), distance_m (end-effector distance after execution), norm_jerk (unitless: the
paper's formula on what the arm executed, the commanded joint positions every task.dt, normalised
with the model's lo/hi; the same measure for every method, issue 10 defect 2), path_jerk (the
paper's per-neuron norm jerk of the planned joint path, one point per fired neuron: planner modes
only, None for the baselines), physical_jerk (rad/s^3, on the executed commands' joint positions),
steps (the plan's neuron steps, or None), path_length (in A', or None),
overshoot_m, reached (bool, or None for the baselines), reason (the plan's reason: "goal",
"no_path", "max_step", ..., or None for the baselines), jerk_scored (bool). A plan that could not be
made has None for every measure, reached False and an ``error`` message.

Jerk is a property of a reach that happened (issue 10, defect 1): a planner's reach that did not
reach its goal (reached False: "no_path", "max_step", "stuck", ...) and a path with fewer than
metrics.MIN_JERK_SAMPLES samples get None for every jerk, and jerk_scored False; their distance
is still scored. The report counts them apart (tables.cell: n_jerk, failures).
"""

from __future__ import annotations

import numpy as np

from reach.shared.evaluation import metrics

# The methods on the same test goals:
#   planner   the default planning mode (plan_default)
#   faithful  Alg. 2 as the paper writes it, one start and one goal neuron (plan_faithful)
#   oracle    IK + minimum-jerk trajectory, the generator of the babbling (an upper bound)
#   replay    the babbled trajectory chosen by replay.choice, replayed from the test start
#   faithful-group  Alg. 2 towards a graded goal group (faithful mode before issue 10)
#   nn        NN inverse model on the babbled samples, minimum-jerk move (inverse_models.py)
#   lwlr      LWLR inverse model on the babbled samples, minimum-jerk move (inverse_models.py)
#   corrected the planner's move, then corrective submovements on the error seen (corrections.py)
#   weighted  spreading that carries the synapse weights (plan.mode = weighted)
#   rrtconnect IK + OMPL RRTConnect + shortcutting + time law (shared/baselines/rrtconnect.py): the
#             classical pipeline, on the body's kinematic model as the oracle (an upper bound too)
METHODS = ("planner", "faithful", "oracle", "replay", "faithful-group", "nn", "lwlr", "corrected", "weighted",
           "rrtconnect")


def score(method: str, exp: str, cond: str, test: int, target: np.ndarray, q0: np.ndarray, ex: dict,
          path_q: np.ndarray | None, cmd: np.ndarray, lo: np.ndarray, hi: np.ndarray, dt: float, start_hand: np.ndarray,
          steps: int | None = None, path_latent: np.ndarray | None = None, reached: bool | None = None,
          reason: str | None = None) -> dict:
    """The record of one reach.

    target: (3,) m; q0: (5,) rad, the test start (unused by the measures, kept for the caller's
    symmetry); ex: the execution, ``{"hand": (T, 3) m, "final_hand": (3,) m}``; path_q: (L, 5) rad,
    the planned joint path, one point per fired neuron (path_jerk), or None for a method without
    one; cmd: (T, 10) [q, qd] commands sent, every ``dt`` s (norm_jerk and physical jerk on
    cmd[:, :5]); lo, hi: (5,) rad, the model's normalisation of the
    commanded joint positions; start_hand: (3,) m, the hand at q0 (for the overshoot);
    path_latent: (L, d) in A', or None; reached: the planner's verdict (None for the baselines);
    reason: the plan's reason (None for the baselines).
    """
    d = metrics.end_effector_distance(target, ex["final_hand"])
    q_exec = np.asarray(cmd)[:, :5]
    scored = reached is not False and len(q_exec) >= metrics.MIN_JERK_SAMPLES
    path_ok = reached is not False and path_q is not None and len(path_q) >= metrics.MIN_JERK_SAMPLES
    return dict(experiment=exp, condition=cond, method=method, test=int(test), goal=[float(x) for x in target],
                distance_m=float(d), norm_jerk=_finite(metrics.norm_jerk(q_exec, lo, hi)) if scored else None,
                path_jerk=_finite(metrics.norm_jerk(path_q, lo, hi)) if path_ok else None,
                physical_jerk=_finite(metrics.physical_jerk(q_exec, dt)) if scored else None, steps=steps,
                path_length=None if path_latent is None else metrics.path_length(path_latent),
                overshoot_m=metrics.overshoot(np.asarray(ex["hand"]), start_hand, target),
                reached=reached, reason=reason, jerk_scored=bool(scored))


def _finite(v: float) -> float | None:
    """v, or None when it is NaN (the record is JSON: no NaN in it)."""
    return float(v) if np.isfinite(v) else None


def failed(method: str, exp: str, cond: str, test: int, target: np.ndarray, message: str) -> dict:
    """The record of a plan that could not be made (the target unreachable for the model): no
    measure, reached False, the reason in ``error``."""
    return dict(experiment=exp, condition=cond, method=method, test=test, goal=target.tolist(),
                distance_m=None, norm_jerk=None, path_jerk=None, physical_jerk=None, steps=None, path_length=None,
                overshoot_m=None, reached=False, reason="unreachable", jerk_scored=False, error=message)
