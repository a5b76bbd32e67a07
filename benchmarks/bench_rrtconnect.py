"""Benchmark the classical pipeline (shared/baselines/rrtconnect.py): per-stage timing medians
and p99 over (start, target) pairs, in free space and with one sphere on the straight path.

Pairs: a babbled start (babble.start_poses, in turn) and an arc target drawn uniformly (seed 0).
The sphere scene puts one sphere of radius 3-10 cm (drawn) at the hand's position half way along
the straight joint-space path from the start to the target's IK (so the oracle's path would hit
it); a pair whose start or target lies in the grown sphere is skipped. Every plan is executed in
the sim with its scene, and its contacts counted. Also the collision checker's checks/s.

Usage: .venv/bin/python benchmarks/bench_rrtconnect.py [--pairs 50] [--budget 1.0] [--resolution 0.002]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from reach.shared.babbling import babble, oracle, task
from dataclasses import replace

from reach.shared.baselines.rrtconnect import DEFAULTS, BaselineConf, plan_rrtconnect
from reach.shared.body import arm, kinematics
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import Scene, scene_from_obstacles
from reach.shared.body.sim import Sim
from reach.shared.config import Config

STAGES = ("ik", "solve", "simplify", "time_law", "total")


def pairs(cfg: Config, n: int) -> list[tuple[np.ndarray, np.ndarray, Scene]]:
    """n (start, target, sphere scene) triples (see the module docstring)."""
    rng = np.random.default_rng(0)
    starts = babble.start_poses(cfg, cfg.task.n_starts)
    out = []
    while len(out) < n:
        q0 = starts[len(out) % len(starts)]
        target = task.sample_goals(rng, cfg, 1)[0]
        radius = float(rng.uniform(0.03, 0.10))
        qg, err = oracle.ik_batch(target[None], q0[None], posture=None)
        mid = kinematics.fk_hand((q0 + qg[0]) / 2)
        scene = scene_from_obstacles([{"sphere": {"centre": mid.tolist(), "radius": radius}}])
        if err[0] > 1e-4 or scene.inside(target[None])[0] or not CollisionChecker(cfg.robot, scene).is_valid(q0):
            continue
        out.append((q0, target, scene))
    return out


def run(cfg: Config, problems, free: bool, budget: float, conf: BaselineConf) -> dict:
    times = {s: [] for s in STAGES}
    ok = contacts = 0
    vertices, raw, durations, checks_per_s = [], [], [], []
    sim = Sim(cfg)
    checkers: dict[Scene, CollisionChecker] = {}
    for i, (q0, target, sphere) in enumerate(problems):
        scene = Scene() if free else sphere
        cc = checkers.setdefault(scene, CollisionChecker(cfg.robot, scene))  # compiled once per scene
        p = plan_rrtconnect(cfg, q0, target, scene, seed=i, time_budget_s=budget, conf=conf, checker=cc)
        for s in STAGES:
            times[s].append(p.timing_ms[s])
        if not p.ok:
            continue
        ok += 1
        vertices.append(len(p.path_q))
        raw.append(p.raw_vertices)
        durations.append(p.duration_s)
        sim.set_scene(scene)
        contacts += sim.execute(p.commands, start=q0).contacts > 0
    return dict(times=times, ok=ok, n=len(problems), contacts=contacts, vertices=vertices, raw=raw,
                durations=durations)


def checker_rate(cfg: Config, scene: Scene, n: int = 5000) -> float:
    cc = CollisionChecker(cfg.robot, scene)
    lim = arm.LIMITS[:5]
    q = np.random.default_rng(1).uniform(lim[:, 0], lim[:, 1], size=(n, 5))
    t = time.perf_counter()
    for qk in q:
        cc.is_valid(qk)
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--budget", type=float, default=1.0, help="RRTConnect time budget per plan, s")
    ap.add_argument("--resolution", type=float, default=DEFAULTS.resolution,
                    help="motion-check resolution, fraction of the joint space's extent (OMPL's default 0.01)")
    args = ap.parse_args()
    cfg = Config()
    conf = replace(DEFAULTS, resolution=args.resolution)
    problems = pairs(cfg, args.pairs)
    print(f"classical pipeline, {len(problems)} (babbled start, arc target) pairs, budget {args.budget} s, "
          f"resolution {conf.resolution}")
    print(f"{'scene':7s} {'stage':9s} {'median ms':>10s} {'p99 ms':>8s}")
    for free in (True, False):
        r = run(cfg, problems, free, args.budget, conf)
        name = "free" if free else "sphere"
        for s in STAGES:
            t = np.array(r["times"][s])
            print(f"{name:7s} {s:9s} {np.median(t):10.2f} {np.percentile(t, 99):8.2f}")
        print(f"{name:7s} ok {r['ok']}/{r['n']}, executions with contacts {r['contacts']}, vertices raw/shortcut "
              f"median {np.median(r['raw']):.0f}/{np.median(r['vertices']):.0f}, duration median "
              f"{np.median(r['durations']):.2f} s")
    print(f"checker: {checker_rate(cfg, problems[0][2]):.0f} checks/s (one sphere), "
          f"{checker_rate(cfg, Scene()):.0f} (free)")


if __name__ == "__main__":
    main()
