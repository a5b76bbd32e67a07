"""What this session's changes to a plan around obstacles save, each on its own (issues 13, 14):
E8's two learned planners on E8's pairs, each pair planned in turns the ways below, in one run.

    .venv/bin/python benchmarks/measure_obstacle_plans.py --home HOME [--pairs 60] [--set validation]

Ways:
- now: ReachPlanner.plan as it is;
- own images: each try of the clearance ladder computes its own start and goal images (the memo
  withheld from ReachPlanner._plan_once, as plan() did before);
- k-d tree ball: the goal images' ball query on scipy's cKDTree (its Python list converted and
  sorted) instead of the compiled HandGrid;
- numpy sorts: the wavefront's seed order by numpy's stable argsort instead of a counting sort,
  the goal neurons sorted whether or not they are, and the walk's goal test on the goal neurons
  sorted in the compact map's numbering instead of looked up through its ids;
- all before: the three together.
Scenes: free (the box scene's pairs without the box) and E8's five.
HOME is a REACH_HOME where E8 ran (as benchmarks/bench_obstacles.py). Masks are built by a
scene's first round (a warm-up round, not counted); then --rounds rounds, the ways' order
rotating per round. Prints and writes (section obstacle_plans of docs/benchmarks.md) the medians
and each way's median per-pair ratio now / way. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_obstacles import e8_goals, e8_planner, e8_scene_pairs  # noqa: E402
from results import table, write_section  # noqa: E402


# way -> the changes it withholds
BEFORE = {"now": (), "own images": ("images",), "k-d tree ball": ("ball",), "numpy sorts": ("sorts",),
          "all before": ("images", "ball", "sorts")}


def _argsort(seeds: np.ndarray) -> np.ndarray:
    return np.argsort(seeds, kind="stable")


def _never(a: np.ndarray) -> bool:
    return False


def _walk_before(g, start, wf, goals_sorted, lam, max_steps):
    """modes/default._walk as it was: the goal neurons sorted in the wavefront's numbering, no ids."""
    from reach.shared.planning.wavefront import compiled_kernels
    k = compiled_kernels()
    B = wf.num.B
    buf = np.empty(max_steps + 2, np.int64)
    n, code = k.walk(B.indptr, B.indices, B.data, wf.wave, wf.scratch.fired, np.sort(wf.local(goals_sorted)),
                     np.zeros(0, np.int64), int(wf.local(start)[0]), float(lam), wf.max_waves + 1.0, int(max_steps),
                     buf)
    return wf.num.neurons(buf[:n]), k.REASON[code]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=60, help="pairs per scene (the first N of E8's)")
    ap.add_argument("--rounds", type=int, default=2, help="measured rounds over the pairs")
    ap.add_argument("--set", choices=("test", "validation"), default="validation")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.evaluator import obstacles
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import goals
    from reach.shared.planning import wavefront
    from reach.shared.planning.modes import default

    now_sorts = (default._walk, wavefront.seed_order, default.is_sorted)

    cfg, exp, seed, goal_set, q_starts = e8_goals(a.home, a.set)
    rows = []
    for method in obstacles.PLANNERS:
        mcfg, rp = e8_planner(a.home, cfg, exp, method)
        conf, shared, grid = mcfg.plan, rp._plan_once, rp.tree_hand

        def own(c, memo=None, **kw):  # each try its own images: the memo withheld
            return shared(c, **kw)

        # the changes this way withholds, the others as they are (default mode's globals: weighted
        # mode imports seed_order by name and keeps the counting sort, but E8's planners run default)
        def use(way: str) -> None:
            before = BEFORE[way]
            rp._plan_once = own if "images" in before else shared
            rp.tree_hand = grid.tree if "ball" in before else grid
            default._walk, wavefront.seed_order, default.is_sorted = (
                (_walk_before, _argsort, _never) if "sorts" in before else now_sorts)

        ways = list(BEFORE)
        for name in ["free"] + [sc.name for sc in obstacle_scenes.SCENES]:
            scene, pairs = e8_scene_pairs(cfg, exp, obstacle_scenes.by_name()["box" if name == "free" else name], goal_set,
                                          q_starts, a.pairs)
            if name == "free":
                scene = None
            t: dict[str, list[float]] = {w: [] for w in ways}
            names = list(ways)
            for rnd in range(a.rounds + 1):  # round 0 builds the masks
                for k in pairs:
                    for way in names[rnd % len(names):] + names[:rnd % len(names)]:
                        use(way)
                        t0 = time.perf_counter()
                        try:
                            rp.plan(conf, target=goal_set.goal[k], start_joints=q_starts[goal_set.start_id[k]],
                                    scene=scene)
                        except (ReachError, goals.Unreachable):
                            pass  # refused: its time still counts
                        if rnd:
                            t[way].append(1e3 * (time.perf_counter() - t0))
            use("now")
            v = {w: np.array(x) for w, x in t.items()}
            rows.append([method, name, str(len(pairs))] + [f"{np.median(v[w]):.2f}" for w in ways]
                        + [f"{np.median(v['now'] / v[w]):.3f}" for w in names[1:]])
            print(rows[-1], flush=True)
    body = table(["planner", "scene", "pairs"] + [f"{w}, ms" for w in BEFORE] + [f"now / {w}" for w in list(BEFORE)[1:]],
                 rows)
    print("\n" + body)
    write_section("obstacle_plans", body, dict(
        title="obstacle_plans (issues 13, 14: plans on E8's pairs, each change of 2026-12-21 withheld in turn)",
        note=(f"ms per whole plan (ReachPlanner.plan with E8's settings, the ladder's tries included), medians over "
              f"{a.rounds} rounds of E8's first {a.pairs} pairs per scene of the {a.set} goals (seed {seed}), the ways in "
              "turns per pair; the masks built in a round not counted. now / way: the median over pairs of the "
              "ratio (< 1: now is faster). own images: each ladder try its own start and goal images; k-d tree ball: "
              "the goal image's ball query on cKDTree instead of HandGrid; numpy sorts: the seed order, the goal "
              "neurons and the walk's goal test by numpy sorts; all before: the three together. free: the box "
              "scene's pairs without the box.")))


if __name__ == "__main__":
    main()
