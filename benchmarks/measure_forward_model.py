"""What a learned forward model of the body buys planner-arm around obstacles (issue 13), on the
validation goals only (babble.validation_seed 1001): never on the test goals.

    .venv/bin/python benchmarks/measure_forward_model.py --home HOME [--pairs 100] [--label L]

HOME: a REACH_HOME where E8 ran (`REACH_HOME=HOME reach experiment E8 --local`). Its planner-arm
model learned with the decoder's body alone (ae.body_model = decoder) is taken as it is and given a
forward model (shared/learning/forward_model.py) fitted on
E8's training set with the ae section's forward_* settings: what ``ae.body_model = forward`` adds
to the same learning (the autoencoder, the map and the bundles do not depend on it). On E8's first
``--pairs`` validation pairs per scene, planner-arm plans with E8's settings (``--set`` after them:
the stored section used plan.clearance_ladder=[0.08,0.01], E8's ladder before the forward body) and
``plan.body_source`` decoded (the decoder's body, E8 before) and forward, each also without the
error ladder; forward also with the forward body's own error; and, as a bound, forward kinematics
in the forward model's place. Every plan is executed in the sim with the scene. Also the two bodies'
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
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="a plan setting after E8's planner-arm ones (e.g. plan.clearance_ladder=[0.08,0.01])")
    ap.add_argument("--label", default="", help="the results section's suffix (lower-case letters, digits, _)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import counts_cell, e8_goals, e8_planner, e8_scene_pairs, reach_counts
    from reach.services.common.store import DatasetStore
    from reach.shared.body import features, kinematics
    from reach.shared.body.sim import Sim
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.learning import forward_model
    from reach.shared.learning.body_error import body_error
    from reach.shared.learning.learn import encode_states, forward_conf, neural_map
    from reach.shared.planning.reach_planner import ReachPlanner
    from results import table, write_section

    cfg, exp, _, val, q_starts = e8_goals(a.home, "validation")
    # E8's planner-arm model as learned with the decoder's body alone (the same autoencoder, map and bundles)
    mcfg, decoded_rp = e8_planner(a.home, cfg, exp, "planner-arm", ["ae.body_model=decoder", *a.sets])
    m = decoded_rp.model
    ds = DatasetStore(a.home, f"train-s{exp.starts}-n{exp.train}-seed{cfg.babble.seed}").load()
    A = ds.states("arm")
    state, report = forward_model.fit(A, ds.episode_index(), "arm", forward_conf(mcfg))
    fwd = forward_model.neuron_bodies(state, m.decoded)
    # the forward body's own error, as the learner measures the decoder's (shared/learning/body_error.py)
    fired, _ = neural_map(m).firing(encode_states(m, A), int(m.config["bundle"]["phi"]))
    fwd_err = body_error(A, fired, m.connected, fwd.astype(np.float64), "arm")
    q = m.decoded[:, features.CMD_Q].astype(np.float64)
    fk = kinematics.joint_positions(q)
    fk = np.stack([fk[:, 2], fk[:, 3], fk[:, 5]], axis=1)  # elbow, wrist, hand
    hand, ew = decoded_rp.bodies("decoded")
    dec = np.concatenate([np.asarray(ew, np.float64).reshape(-1, 2, 3), np.asarray(hand, np.float64)[:, None]], 1)
    errs = {name: np.linalg.norm(b - fk, axis=2).max(axis=1) for name, b in
            (("decoded", dec), ("forward", fwd.astype(np.float64)))}
    err_text = "; ".join(f"{k}: median {100 * np.median(e):.3f} cm, p90 {100 * np.percentile(e, 90):.3f}, p99 "
                         f"{100 * np.percentile(e, 99):.3f}, max {100 * e.max():.2f}" for k, e in errs.items())
    spread = "; ".join(f"{k}: median {100 * np.median(e):.2f} cm, p90 {100 * np.percentile(e, 90):.2f}" for k, e in
                       (("the decoder's", m.body_error), ("the forward body's", fwd_err)))
    print(f"forward model: {report}\nbody against FK at the decoded joints (largest of elbow, wrist, hand): {err_text}"
          f"\nbody error (plan.error_ladder's unit): {spread}")
    # the planners: one model each way (the planner reads Model.forward_body and Model.body_error);
    # the FK body is a bound, not a planner: forward kinematics where the forward model stands
    planners = {
        "decoded": ReachPlanner(dataclasses.replace(m, forward_state=state, forward_body=fwd), cfg.task.dt),
        "forward, its own error": ReachPlanner(dataclasses.replace(m, forward_state=state, forward_body=fwd,
                                                                   body_error=fwd_err), cfg.task.dt),
        "FK (a bound)": ReachPlanner(dataclasses.replace(m, forward_state=state,
                                                         forward_body=fk.astype(np.float32)), cfg.task.dt)}
    planners["forward"] = planners["decoded"]
    ladder = " -> ".join(f"{c:g}" for c in (*mcfg.plan.clearance_ladder, mcfg.plan.hand_clearance)) + " m"
    variants = {"decoded": ("decoded", "decoded", True), "decoded, no error ladder": ("decoded", "decoded", False),
                "forward": ("forward", "forward", True), "forward, no error ladder": ("forward", "forward", False),
                "forward, its own error": ("forward, its own error", "forward", True),
                "FK (a bound)": ("FK (a bound)", "forward", True)}
    sim = Sim(cfg)
    rows, tot = [], {k: np.zeros(5, int) for k in variants}
    for spec in obstacle_scenes.SCENES:
        scene, pairs = e8_scene_pairs(cfg, exp, spec, val, q_starts, a.pairs)
        cells = []
        for name, (who, src, el) in variants.items():
            rp = planners[who]
            conf = dataclasses.replace(mcfg.plan, body_source=src, error_ladder=mcfg.plan.error_ladder if el else ())
            n = reach_counts(rp, conf, sim, scene, pairs, val, q_starts)
            tot[name] += n
            cells.append(counts_cell(n))
        rows.append([spec.name] + cells)
        print(rows[-1], flush=True)
    rows.append(["all five"] + [counts_cell(tot[k]) for k in variants])
    body = table(["scene"] + [f"{k}: collided / planned, reached, successes / pairs" for k in variants], rows)
    print("\n" + body)
    write_section("forward_model" + (f"_{a.label}" if a.label else ""), body, dict(
        title=f"forward_model{' ' + a.label if a.label else ''} (issue 13: planner-arm on a learned forward model's body)",
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's first {a.pairs} pairs per scene, planner-arm "
              f"with E8's settings{' and ' + ', '.join(a.sets) if a.sets else ''} (the ladder {ladder}, the error ladder "
              f"{list(mcfg.plan.error_ladder)}; model {m.version}, {len(m.connected)} connected neurons, and a forward "
              f"model fitted on E8's training set, {len(A)} samples: hidden {report['hidden']}, {report['updates']} "
              f"updates, {report['seconds']:.1f} s; held-out episodes' error per point elbow / wrist / hand "
              f"{report.get('test_error_cm')} cm), each plan executed in the sim with the scene; successes: reached, no "
              f"contact, within 2 cm (E8's tune rule). Columns: plan.body_source decoded or forward, with and without "
              f"the error ladder (multiples of the decoder's body error, Model.body_error); forward with the forward "
              f"body's own error instead (the largest miss between the seen body and the forward body of a neuron "
              f"over the samples that fired it); and forward kinematics in the forward model's place, a bound and not "
              f"a planner. The bodies against forward kinematics at each connected neuron's decoded joints, the "
              f"largest of elbow, wrist and hand: {err_text}. The body error: {spread} "
              f"(benchmarks/measure_forward_model.py).")))


if __name__ == "__main__":
    main()
