"""What a new scene costs the learned planners before their first plan around it: the inhibited
neurons of every clearance the ladder tries (issue 13: a client may place an obstacle at every
call), on E8's two models.

    .venv/bin/python benchmarks/measure_scene_masks.py --home HOME [--reps 5] [--label L]

HOME is a REACH_HOME where E8 ran (as benchmarks/bench_obstacles.py). Per planner (planner: the
hand; planner-arm: the arm template, plan.body = template) and scene, with the planner's caches
emptied before each measurement, in turns:
- one pass: ReachPlanner.inhibited for each rung of E8's ladder with upto = the largest rung, as a
  plan with the ladder asks (the body's distances measured once, each rung's mask a comparison);
- a pass per rung: ReachPlanner.inhibited for each rung alone (no upto, the caches emptied
  before each rung), the baseline.
The masks of the two ways are compared neuron by neuron. Median over --reps of the time for all
rungs, ms. Then, with E8's error ladder (plan.error_ladder): every mask a plan asks of a new scene
in the order it asks (each multiple, largest first, then 0, each rung with upto the largest), the
caches emptied before each measurement, in the threads body_kernels.split_rows uses and in one, and
against the same masks from one pass with every neuron's
cap grown by the largest body error (what ReachPlanner.inhibited did before each neuron got its
own cap), in turns; the digest (sha1 of the masks) shows the masks are the same, here and in a
run on another checkout. On a checkout before the distances (ReachPlanner.inhibited without upto) only the pass
per rung runs: run the script there too, in the same hour, to compare. Writes the section
scene_masks (scene_masks_LABEL with --label) of docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_obstacles import _model_for  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--reps", type=int, default=5, help="measurements per scene and way")
    ap.add_argument("--label", default="", help="section suffix (e.g. before)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.services.evaluator import obstacles
    from reach.services.evaluator.experiments import experiments
    from reach.shared import config
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning.reach_planner import ReachPlanner

    from reach.shared.planning import body_kernels, inhibition
    threads = getattr(body_kernels, "THREADS", None)  # the pass split over threads (split_rows)
    one_pass = "upto" in inspect.signature(ReachPlanner.inhibited).parameters
    own_caps = "kappa" in inspect.signature(ReachPlanner.scene_distances).parameters  # each neuron its cap
    # the body the plans inhibit on (plan.body_source), where the code has a choice of it
    has_source = "source" in inspect.signature(ReachPlanner.inhibited).parameters
    cfg = config.load(None)
    exp = experiments()["E8"]
    rows = []
    for method in obstacles.PLANNERS:
        mcfg = config.override(cfg, obstacles.planner_settings(exp, method))
        version = _model_for(a.home, mcfg, store)
        rp = ReachPlanner(store.load_model(a.home, version), cfg.task.dt)
        conf = mcfg.plan
        kw = {"source": conf.body_source} if has_source else {}
        # the tries' order as reach_planner.ladders gives it, written out: the script also runs on checkouts
        # from before that function (to compare their code)
        rungs = sorted({*map(float, conf.clearance_ladder), float(conf.hand_clearance)}, reverse=True)
        kappas = [*sorted({float(k) for k in conf.error_ladder} - {0.0}, reverse=True), 0.0]

        def fresh() -> None:
            rp._inhibited.clear()
            getattr(rp, "_distances", {}).clear()

        def masks(upto: float | None) -> tuple[float, list[np.ndarray]]:
            fresh()
            out, ms = [], 0.0
            for c in rungs:
                if upto is None:
                    fresh()  # each rung its own pass
                t0 = time.perf_counter()
                out.append(rp.inhibited(scene, c, conf.body, **kw) if upto is None
                           else rp.inhibited(scene, c, conf.body, upto=upto, **kw))
                ms += time.perf_counter() - t0
            return 1e3 * ms, out

        def ladder_masks() -> tuple[float, str]:
            fresh()
            t0 = time.perf_counter()
            out = [rp.inhibited(scene, c, conf.body, upto=rungs[0], kappa=k, **kw) for k in kappas for c in rungs]
            ms = 1e3 * (time.perf_counter() - t0)
            return ms, digest(out)

        def uniform_masks() -> tuple[float, str]:
            fresh()
            err = rp.model.body_error.astype(np.float64)
            t0 = time.perf_counter()
            reach = float(scene.margin) + rungs[0]
            d = rp.scene_distances(scene, conf.body, reach + kappas[0] * float(err.max()), **kw)
            out = [inhibition.mask_of(d, rp.model.connected, rp.graph.n, float(scene.margin) + c + k * err)
                   for k in kappas for c in rungs]
            return 1e3 * (time.perf_counter() - t0), digest(out)

        def digest(masks: list[np.ndarray]) -> str:
            return hashlib.sha1(b"".join(np.packbits(m).tobytes() for m in masks)).hexdigest()[:12]

        for spec in obstacle_scenes.SCENES:
            scene = spec.scene(cfg)
            t_one, t_each, same, t_err, t_uni, t_1, digests = [], [], True, [], [], [], set()
            for _ in range(a.reps):
                if len(kappas) > 1:
                    ms, dig = ladder_masks()
                    t_err.append(ms)
                    digests.add(dig)
                    if threads is not None:  # the same pass in one thread
                        threads_were, body_kernels.THREADS = body_kernels.THREADS, 1
                        try:
                            ms, dig = ladder_masks()
                        finally:
                            body_kernels.THREADS = threads_were
                        t_1.append(ms)
                        digests.add(dig)
                    if own_caps:
                        ms, dig = uniform_masks()
                        t_uni.append(ms)
                        digests.add(dig)
                ms, each = masks(None)
                t_each.append(ms)
                if one_pass:
                    ms, one = masks(rungs[0])
                    t_one.append(ms)
                    same &= all(np.array_equal(x, y) for x, y in zip(one, each))
            e = float(np.median(t_each))
            o = float(np.median(t_one)) if one_pass else float("nan")
            rows.append([method, spec.name, " / ".join(f"{c:g}" for c in rungs),
                         " / ".join(str(int(m.sum())) for m in each), f"{e:.1f}",
                         f"{o:.1f}" if one_pass else "-", f"{o / e:.2f}" if one_pass else "-",
                         ("yes" if same else "NO") if one_pass else "-",
                         " / ".join(f"{k:g}" for k in kappas), f"{np.median(t_err):.1f}" if t_err else "-",
                         f"{np.median(t_uni):.1f}" if t_uni else "-",
                         f"{np.median(t_err) / np.median(t_uni):.2f}" if t_uni else "-",
                         f"{np.median(t_1):.1f}" if t_1 else "-",
                         f"{np.median(t_err) / np.median(t_1):.2f}" if t_1 else "-",
                         " ".join(sorted(digests)) or "-"])
            print(rows[-1], flush=True)
    body = table(["planner", "scene", "rungs (m)", "inhibited neurons per rung", "a pass per rung, ms",
                  "one pass, ms", "one / per rung", "same masks", "error multiples", "with them, ms",
                  "with them, the largest error's cap, ms", "own caps / largest error's", "one thread, ms",
                  "threads / one", "their masks' digest"],
                 rows)
    print("\n" + body)
    write_section("scene_masks" + (f"_{a.label}" if a.label else ""), body, dict(
        title="scene_masks (issue 13: what a new scene costs before the first plan around it)" +
              (f", {a.label}" if a.label else ""),
        note=(f"ms for every rung's mask of E8's ladder on a new scene, median of {a.reps} with the planner's caches "
              "emptied, the two ways in turns: a pass per rung (ReachPlanner.inhibited per clearance, the caches emptied "
              "before each) and one pass "
              "(the body's distances up to the largest rung once, every rung's mask a comparison: what a plan with "
              "the ladder does). planner: the hand; planner-arm: the arm template on the decoded elbow, wrist and "
              "hand. same masks: the two ways' masks equal neuron by neuron." +
              ("" if one_pass else " This checkout has no one pass (ReachPlanner.inhibited without upto): "
               "its columns are -."))))


if __name__ == "__main__":
    main()
