"""IK for the classical baseline: mink (differential IK as a QP on the MuJoCo model) against the
oracle's damped least squares (shared/babbling/oracle.py), on arc targets from babbled starts.

Solvers: oracle (with its null-space pull towards the start, as the babbler and the oracle
baseline use it), oracle-np (no posture: it stops at tol), mink. Prints, per solver: reached (< 1e-4 m), hand error median / max (m), time per target median /
p99 (ms), joint-limit violations (beyond arm.LIMITS, and inside the oracle's 2 deg margin).
Usage: .venv/bin/python benchmarks/bench_ik_baseline.py [--n 100]
"""

from __future__ import annotations

import argparse
import time

import mink
import mujoco
import numpy as np

from reach.shared.babbling import babble, oracle, task
from reach.shared.body import arm, kinematics, robot
from reach.shared.config import Config

N_J = arm.N_ACTIVE
TOL = 1e-4


def mink_ik(model: mujoco.MjModel, target: np.ndarray, q0: np.ndarray, max_iter: int = 200,
            dt: float = 0.1) -> np.ndarray:
    """mink: the hand site position task, a light posture pull to q0 (as the oracle's null-space
    pull), the wrist frozen (an equality constraint), the configuration limits with the oracle's
    2 deg margin; integrate until the hand is within TOL."""
    q_full = np.zeros(model.nq)
    q_full[:N_J] = q0
    conf = mink.Configuration(model, q_full)
    hand = mink.FrameTask("hand", "site", position_cost=1.0, orientation_cost=0.0, lm_damping=1e-3)
    hand.set_target(mink.SE3.from_translation(target))
    post = mink.PostureTask(model, cost=1e-3)
    post.set_target(q_full)
    freeze = mink.DofFreezingTask(model, dof_indices=[5, 6])
    limits = [mink.ConfigurationLimit(model, min_distance_from_limits=oracle.LIMIT_MARGIN)]
    for _ in range(max_iter):
        err = np.linalg.norm(conf.get_transform_frame_to_world("hand", "site").translation() - target)
        if err < TOL:
            break
        v = mink.solve_ik(conf, [hand, post], dt, "daqp", damping=1e-6, limits=limits, constraints=[freeze])
        conf.integrate_inplace(v, dt)
    return conf.q[:N_J].copy()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100)
    args = ap.parse_args()
    cfg = Config()
    rng = np.random.default_rng(0)
    starts = babble.start_poses(cfg, cfg.task.n_starts)
    q0s = starts[rng.integers(len(starts), size=args.n)]
    targets = task.sample_goals(rng, cfg, args.n)
    model = robot.load_model(cfg.robot)
    lim = arm.LIMITS[:N_J]
    rows = {}
    for name in ("oracle", "oracle-np", "mink"):
        qs, ms = [], []
        for q0, g in zip(q0s, targets):
            t = time.perf_counter()
            if name.startswith("oracle"):  # oracle-np: no posture pull, stops at tol
                q, _ = oracle.ik_batch(g[None], q0[None], posture=None if name == "oracle-np" else q0[None])
                q = q[0]
            else:
                q = mink_ik(model, g, q0)
            ms.append((time.perf_counter() - t) * 1e3)
            qs.append(q)
        qs = np.array(qs)
        err = np.linalg.norm(kinematics.fk_hand(qs) - targets, axis=-1)
        beyond = ((qs < lim[:, 0] - 1e-9) | (qs > lim[:, 1] + 1e-9)).any(axis=1).sum()
        in_margin = ((qs < oracle.LO - 1e-6) | (qs > oracle.HI + 1e-6)).any(axis=1).sum()
        rows[name] = (int((err < TOL).sum()), float(np.median(err)), float(err.max()), float(np.median(ms)),
                      float(np.percentile(ms, 99)), int(beyond), int(in_margin),
                      float(np.median(np.abs(qs - q0s).sum(axis=1))))
    print(f"IK on {args.n} arc targets from babbled starts (tol {TOL} m)")
    print(f"{'solver':8s} {'reached':>8s} {'err med m':>10s} {'err max m':>10s} {'ms med':>7s} {'ms p99':>7s} "
          f"{'>limits':>8s} {'in 2deg':>8s} {'|dq| med':>9s}")
    for name, r in rows.items():
        print(f"{name:8s} {r[0]:8d} {r[1]:10.2e} {r[2]:10.2e} {r[3]:7.2f} {r[4]:7.2f} {r[5]:8d} {r[6]:8d} {r[7]:9.3f}")


if __name__ == "__main__":
    main()
