"""Benchmark of the simulation core: 50 reaches of 2-4 s through Sim.execute vs. bare mj_step.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--reaches 50] [--seed 0] [--set robot.timestep=0.004]``. Not collected by pytest.
Prints simulated seconds per wall second (= times real time) for execute, the same for bare
``mj_step`` on the same model in the same process (the baseline), their ratio, and the tracking
figures of the reaches. The aim is >= 200x real time.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from reach.shared.body import arm, features
from reach.shared.config import Config, override
from reach.shared.body.sim import Sim
from results import table, write_section

N_J = arm.N_ACTIVE
AIM = 200.0


def min_jerk(q0: np.ndarray, q1: np.ndarray, duration: float, dt: float) -> np.ndarray:
    """Minimum-jerk command (T, 10) = [q, qd] from q0 to q1 (rad) over duration s, every dt s."""
    s = np.arange(0.0, duration + 1e-9, dt) / duration
    pos = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    vel = (q1 - q0) * ((30 * s**2 - 60 * s**3 + 30 * s**4) / duration)[:, None]
    return np.hstack([pos, vel])


def random_reaches(n: int, dt: float, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """n (start (5,), cmd (T, 10)) pairs: random poses inside the limits, 2-4 s minimum jerk."""
    lo, hi = arm.LIMITS[:N_J, 0] + 0.1, arm.LIMITS[:N_J, 1] - 0.1
    out = []
    for _ in range(n):
        q0 = rng.uniform(lo, hi)
        q1 = np.clip(q0 + rng.uniform(-0.6, 0.6, N_J), lo, hi)
        out.append((q0, min_jerk(q0, q1, float(rng.uniform(2.0, 4.0)), dt)))
    return out


def bare_step_rate(sim: Sim, seconds: float) -> float:
    """Simulated s per wall s of plain mj_step over ``seconds`` simulated s (ctrl held), fresh data."""
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:N_J] = d.ctrl[:N_J] = [0.3, -0.3, 0.2, 0.8, 0.3]
    n = int(seconds / m.opt.timestep)
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    return n * m.opt.timestep / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reaches", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="best of this many interleaved runs")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="config override, e.g. --set robot.control_substeps=10")
    args = ap.parse_args()

    cfg = override(Config(), args.set) if args.set else Config()
    sim = Sim(cfg)
    reaches = random_reaches(args.reaches, cfg.task.dt, np.random.default_rng(args.seed))
    sim.execute(reaches[0][1], start=reaches[0][0])  # warm-up

    sim_s = sum((len(cmd) - 1) * cfg.task.dt + cfg.robot.settle_s for _, cmd in reaches)
    # The machine is shared: interleave the two measurements (same simulated time each) and keep
    # the best of each.
    bases, walls = [], []
    for _ in range(args.repeats):
        bases.append(bare_step_rate(sim, sim_s))
        t0 = time.perf_counter()
        exs = [sim.execute(cmd, start=q0) for q0, cmd in reaches]
        walls.append(time.perf_counter() - t0)
    base, wall = max(bases), min(walls)
    joint_err = [np.abs(ex.samples[:, features.Q] - cmd[:, :N_J]).max() for ex, (_, cmd) in zip(exs, reaches)]
    hand_err = [np.linalg.norm(ex.final_hand - sim.fk(cmd[-1, :N_J])[0]) for ex, (_, cmd) in zip(exs, reaches)]

    rate = sim_s / wall
    r = cfg.robot
    print(f"model: timestep {r.timestep * 1e3:g} ms, control every {r.control_substeps} steps "
          f"({r.timestep * r.control_substeps * 1e3:g} ms), sample dt {cfg.task.dt * 1e3:g} ms")
    print(f"execute: {len(reaches)} reaches, {sim_s:.1f} simulated s (incl. {r.settle_s:g} s settle each) "
          f"in {wall:.3f} wall s (best of {args.repeats})")
    print(f"execute:     {rate:8.1f} simulated s per wall s = {rate:6.1f}x real time "
          f"({wall / len(reaches) * 1e3:.1f} ms per reach)")
    print(f"bare mj_step:{base:8.1f} simulated s per wall s = {base:6.1f}x real time "
          f"({r.timestep / base * 1e6:.2f} us per step)")
    print(f"ratio execute / bare stepping: {rate / base:.3f}")
    print(f"tracking: max joint error {max(joint_err) * 1e3:.2f} mrad (median of reaches "
          f"{np.median(joint_err) * 1e3:.2f}); final hand error max {max(hand_err) * 1e3:.3f} mm")
    print(f"aim >= {AIM:g}x real time: {'met' if rate >= AIM else 'NOT met'}")
    write_section("sim", table(["what", "figure", "baseline in the same process"], [
        [f"sim execute ({r.timestep * 1e3:g} ms step, {r.timestep * r.control_substeps * 1e3:g} ms control), "
         f"{len(reaches)} reaches, {sim_s:.1f} simulated s, best of {args.repeats}",
         f"{rate:.0f}x real time ({wall / len(reaches) * 1e3:.1f} ms per reach)",
         f"bare `mj_step` {base:.0f}x (ratio {rate / base:.2f})"],
        ["tracking", f"max joint error {max(joint_err) * 1e3:.2f} mrad (median {np.median(joint_err) * 1e3:.2f}); "
         f"final hand error max {max(hand_err) * 1e3:.3f} mm", ""]]))


if __name__ == "__main__":
    main()
