"""What a learned forward model of the body buys planner-arm around obstacles (issue 13), on the
validation goals only (babble.validation_seed 1001): never on the test goals.

    .venv/bin/python benchmarks/measure_forward_model.py --home HOME [--pairs 100] [--label L]

HOME: a REACH_HOME where E8 ran (`REACH_HOME=HOME reach experiment E8 --local`). Its planner-arm
model is taken as it is and given a forward model (shared/learning/forward_model.py) fitted on
E8's training set with the ae section's forward_* settings: what ``ae.body_model = forward`` adds
to the same learning (the autoencoder, the map and the bundles do not depend on it). On E8's first
``--pairs`` validation pairs per scene, planner-arm plans with E8's settings and
``plan.body_source`` decoded (the decoder's body, E8 before) and forward, and with each also
without the error ladder; every plan is executed in the sim with the scene. Also the two bodies'
distance from forward kinematics at each connected neuron's decoded joints (FK here is the judge,
as the sim is; the planner knows none). Prints a markdown table and writes section
forward_model (forward_model_LABEL) of docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True)
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--label", default="", help="the results section's suffix (lower-case letters, digits, _)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import e8_goals, e8_planner, e8_scene_pairs
    from reach.services.common.store import DatasetStore
    from reach.shared.body import features, kinematics
    from reach.shared.body.sim import Sim
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.learning import forward_model
    from reach.shared.learning.learn import forward_conf
    from reach.shared.planning import goals
    from reach.shared.planning.reach_planner import ReachPlanner
    from results import table, write_section

    cfg, exp, _, val, q_starts = e8_goals(a.home, "validation")
    mcfg, decoded_rp = e8_planner(a.home, cfg, exp, "planner-arm")
    m = decoded_rp.model
    ds = DatasetStore(a.home, f"train-s{exp.starts}-n{exp.train}-seed{cfg.babble.seed}").load()
    state, report = forward_model.fit(ds.states("arm"), ds.episode_index(), "arm", forward_conf(mcfg))
    model = dataclasses.replace(m, forward_state=state, forward_body=forward_model.neuron_bodies(state, m.decoded))
    rp = ReachPlanner(model, cfg.task.dt)
    q = m.decoded[:, features.CMD_Q].astype(np.float64)
    fk = kinematics.joint_positions(q)
    fk = np.stack([fk[:, 2], fk[:, 3], fk[:, 5]], axis=1)  # elbow, wrist, hand
    hand, ew = rp.bodies("decoded")
    dec = np.concatenate([np.asarray(ew, np.float64).reshape(-1, 2, 3), np.asarray(hand, np.float64)[:, None]], 1)
    errs = {name: np.linalg.norm(b - fk, axis=2).max(axis=1) for name, b in
            (("decoded", dec), ("forward", model.forward_body.astype(np.float64)))}
    err_text = "; ".join(f"{k}: median {100 * np.median(e):.3f} cm, p90 {100 * np.percentile(e, 90):.3f}, p99 "
                         f"{100 * np.percentile(e, 99):.3f}, max {100 * e.max():.2f}" for k, e in errs.items())
    print(f"forward model: {report}\nbody against FK at the decoded joints (largest of elbow, wrist, hand): {err_text}")
    variants = {f"{src}{'' if el else ', no error ladder'}": dataclasses.replace(
        mcfg.plan, body_source=src, error_ladder=mcfg.plan.error_ladder if el else ())
        for src in ("decoded", "forward") for el in (True, False)}
    sim = Sim(cfg)
    rows, tot = [], {k: np.zeros(5, int) for k in variants}
    for spec in obstacle_scenes.SCENES:
        scene, pairs = e8_scene_pairs(cfg, exp, spec, val, q_starts, a.pairs)
        cells = []
        for name, conf in variants.items():
            n = np.zeros(5, int)  # pairs, planned (not refused), reached, collided, successes (E8's tune rule)
            for k in pairs:
                target, q0 = val.goal[k], q_starts[val.start_id[k]]
                n[0] += 1
                try:
                    p = rp.plan(conf, target=target, start_joints=q0, scene=scene)
                except (ReachError, goals.Unreachable):
                    continue
                n[1] += 1
                n[2] += bool(p.reached)
                ex = sim.execute_in(scene, p.commands, start=p.commands[0, :5])
                n[3] += ex.contacts > 0
                n[4] += bool(p.reached) and ex.contacts == 0 and np.linalg.norm(ex.final_hand - target) < 0.02
            tot[name] += n
            cells.append(_cell(n))
        rows.append([spec.name] + cells)
        print(rows[-1], flush=True)
    rows.append(["all five"] + [_cell(tot[k]) for k in variants])
    body = table(["scene"] + [f"body source {k}: collided / planned, reached, successes / pairs" for k in variants], rows)
    print("\n" + body)
    write_section("forward_model" + (f"_{a.label}" if a.label else ""), body, dict(
        title=f"forward_model{' ' + a.label if a.label else ''} (issue 13: planner-arm on a learned forward model's body)",
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's first {a.pairs} pairs per scene, planner-arm "
              f"with E8's settings (model {m.version} and a forward model fitted on E8's training set: hidden "
              f"{report['hidden']}, {report['updates']} updates, {report['seconds']:.1f} s; held-out episodes' error "
              f"per point elbow / wrist / hand {report.get('test_error_cm')} cm), each plan executed in the sim with "
              f"the scene; successes: reached, no contact, within 2 cm (E8's tune rule). The bodies against forward "
              f"kinematics at each connected neuron's decoded joints, the largest of elbow, wrist and hand: "
              f"{err_text} (benchmarks/measure_forward_model.py).")))


def _cell(c: np.ndarray) -> str:
    """collided / planned (%), reached, successes of counts c (pairs, planned, reached, collided, successes)."""
    return f"{c[3]} / {c[1]} ({100 * c[3] / max(c[1], 1):.1f} %), reached {c[2]}, successes {c[4]} / {c[0]}"


if __name__ == "__main__":
    main()
