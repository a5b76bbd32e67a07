"""Where the learned planners' collisions around obstacles come from (issue 13), on the validation
goals only (babble.validation_seed 1001): never on the test goals.

    .venv/bin/python benchmarks/measure_collision_causes.py --home HOME [--pairs 60] [--skip 0] [--label NAME]

HOME: a REACH_HOME where E8 ran. On E8's first ``--pairs`` validation pairs per scene (from pair
``--skip`` on: the pairs after those a choice was made on), each
learned planner plans with E8's settings and the plan is executed in the sim with the scene.
Every reach that touched is put in the first class that holds, checked with forward kinematics
and MuJoCo's collision model of the scene (a diagnostic outside the planner, which knows no FK):
  neurons    the decoded joints of a neuron on the path touch (the map's prediction error: the
             neuron's decoded body, what the inhibition saw, was clear);
  between    the joint path through the neurons before smoothing (the start, then each path
             neuron's decoded commanded joints), straight between them every 0.01 rad, touches:
             the path cuts between two clear neurons (how clear: the smallest distance of the
             arm to the scene at those two points, and the segment's largest joint step);
  smoothing  the commanded path (smoothed, then timed; straight between its samples every
             0.01 rad) touches where the unsmoothed one does not;
  tracking   only the executed motion touches (the arm lags or overshoots the commands).
Also the clearance of the ladder each plan was made at, and how deep and how long the contacts
were. Prints and writes section collision_causes of docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import table, write_section  # noqa: E402

CLASSES = ("neurons", "between", "smoothing", "tracking")


def straight(q: np.ndarray, step: float = 0.01) -> np.ndarray:
    """The joint path q (L, 5) sampled straight between its points, at most ``step`` rad apart on
    any joint, (M, 5)."""
    out = [q[:1]]
    for a, b in zip(q[:-1], q[1:]):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out)


def _total(method: str, t: dict) -> list:
    """The all-five-scenes row of ``method``'s counts ``t``."""
    return [method, "all five", t["plans"], t["collided"], *[t[c] for c in CLASSES], "", "", "", ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=60)
    ap.add_argument("--skip", type=int, default=0, help="leave out each scene's first SKIP pairs")
    ap.add_argument("--label", default="", help="the results section's suffix (lower-case letters, digits, _)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import e8_validation_plans
    from reach.shared.body import features
    from reach.shared.body.collision import CollisionChecker
    from reach.shared.body.sim import Sim
    from reach.shared.evaluation import obstacle_scenes

    sim, rows, tot, cfg = None, [], {}, None
    for cfg, method, rp, spec, scene, plans in e8_validation_plans(a.home, a.pairs, a.skip):
        sim = sim or Sim(cfg)
        tot.setdefault(method, dict(plans=0, collided=0, **{c: 0 for c in CLASSES}))
        touch = CollisionChecker(cfg.robot, scene, margin=0.0)
        n = dict(plans=0, collided=0, **{c: 0 for c in CLASSES})
        rungs: dict[tuple[float, float], list[int]] = {}  # (body error's multiple, clearance m) -> plans, collided
        steps, depth, cut = [], [], []
        for target, q0, p in plans:
            ex = sim.execute_in(scene, p.commands, start=p.commands[0, :5])
            n["plans"] += 1
            hit = ex.contacts > 0
            r = rungs.setdefault((float(p.error_kappa or 0.0), float(p.clearance)), [0, 0])
            r[0] += 1
            r[1] += hit
            if not hit:
                continue
            n["collided"] += 1
            steps.append(ex.contacts)
            depth.append(ex.max_penetration_m)
            q_neurons = rp.model.decoded[rp.row(p.neurons), features.CMD_Q].astype(np.float64)
            q_path = np.vstack([q0[None], q_neurons])  # as ReachPlanner builds it
            if not touch.valid_batch(q_neurons).all():
                n["neurons"] += 1
            elif not touch.valid_batch(straight(q_path)).all():
                n["between"] += 1
                i = next(i for i in range(len(q_path) - 1) if not touch.valid_batch(straight(q_path[i:i + 2])).all())
                cut.append((min(touch.clearance(q_path[i]), touch.clearance(q_path[i + 1])),
                            float(np.abs(q_path[i + 1] - q_path[i]).max())))
            elif not touch.valid_batch(straight(p.commands[:, :5].astype(np.float64))).all():
                n["smoothing"] += 1
            else:
                n["tracking"] += 1
        for c in n:
            tot[method][c] += n[c]
        rung_text = ", ".join(f"{c:g} m{f' + {k:g} x error' if k else ''}: {r[1]} / {r[0]}"
                              for (k, c), r in sorted(rungs.items(), reverse=True))
        rows.append([method, spec.name, n["plans"], n["collided"], *[n[c] for c in CLASSES], rung_text,
                     f"{np.median(steps):.0f}" if steps else "-", f"{1e3 * np.median(depth):.1f}" if depth else "-",
                     "; ".join(f"{1e3 * c:.1f} mm, {st:.3f} rad" for c, st in cut) or "-"])
        print(rows[-1], flush=True)
        if spec is obstacle_scenes.SCENES[-1]:  # the planner's last scene: its row over all five
            rows.append(_total(method, tot[method]))
    header = ["planner", "scene", "plans", "collided", "a path neuron's joints touch", "straight between clear neurons",
              "only the smoothed commands", "only the executed motion", "collided / plans at each clearance",
              "contact steps, median", "deepest penetration, median (mm)",
              "between: the two neurons' smaller clearance by FK, the segment's largest joint step"]
    body = table(header, rows)
    print("\n" + body)
    write_section("collision_causes" + (f"_{a.label}" if a.label else ""), body, dict(
        title=f"collision_causes{' ' + a.label if a.label else ''} (issue 13: what makes the learned planners touch an obstacle)",
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's "
              f"{f'pairs {a.skip + 1}-{a.pairs}' if a.skip else f'first {a.pairs} pairs'} per scene (as many as there are), each learned "
              "planner with E8's settings, every plan executed in the sim with the scene. A reach that touched is "
              "counted in the first class that holds, checked with forward kinematics against the scene (margin 0): "
              "a neuron's decoded joints; the joint path straight between the neurons; the smoothed commands; else "
              "the executed motion alone (benchmarks/measure_collision_causes.py).")))


if __name__ == "__main__":
    main()
