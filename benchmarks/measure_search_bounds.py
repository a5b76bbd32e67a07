"""How much of the map a different search could leave untouched, with the same plans (issue 14:
"the remaining cost is spreading itself"). Counts neurons, times nothing.

    .venv/bin/python benchmarks/measure_search_bounds.py --home HOME [--e8 E8HOME] [--tests 100] [--pairs 40]

Default mode's walk takes a shortest path in synapse hops (lambda / (max_waves + 1) > max F: the
wave decides, F only breaks ties; modes/default.py), so a search that gives the exact wave of
every neuron on a shortest path from the start to the goal group, and a larger or no wave
elsewhere, gives the same plan. With g the wave (hops to the goal group, seed waves included),
d the hops from the start group and D the start's wave, the wavefront activates every neuron
with g <= D; what other exact searches would have to touch, per plan that reached:
  shortest paths  g + d = D: what a perfect lower bound of d would let A* settle, a floor;
  ALT K           A* ordered by g + h with h the landmark lower bound of d (K landmarks on the
                  map without obstacles, picked two ways: landmarks(); hops to and from each,
                  the bound max over landmarks of d(L, v) - max d(L, start), min d(start, L) -
                  d(v, L)); it settles the neurons with g + h <= D;
  joints          A* with h = (joint distance to the nearest start neuron) / (the largest joint
                  step of any synapse), the decoded joints;
  bidirectional   a breadth-first search from each side, meeting in the middle: the fewest
                  neurons over the ways of splitting D between the two sides, and what
                  expanding the side with the smaller frontier first touches.
Each figure is the median over plans of (neurons it touches) / (neurons the wavefront activates).

Plans: HOME's model (a REACH_HOME with a CURRENT model: the eight-start demo), the first
--tests held-out goals of its largest test set from their babbled starts, default mode; with --e8
(a REACH_HOME where E8 ran), planner's plans of E8's first --pairs validation pairs (seed 1001)
in free space (the box's pairs without it), around the pillar and through the gap, E8's settings,
every try of the clearance ladder and the wider goal image that reached. The plans are the
planner's own (ReachPlanner.plan): this script only watches plan_default's calls. Prints and
writes section search_bounds of docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import table, write_section  # noqa: E402

INF = np.inf


def landmarks(cB: sp.csr_matrix, cP: sp.csr_matrix, k: int, pick_from: str) -> tuple[np.ndarray, np.ndarray]:
    """(to (k, nc), back (k, nc)): hops from each of k landmarks along B and along B.T (to it),
    inf where none, on the map without obstacles. Landmarks, by ``pick_from``:
      far      farthest-first from node 0: each next one the node farthest (in hops, either way)
               from its nearest landmark so far, a node no landmark reaches or is reached by
               farthest of all;
      upstream a seeded random node first, then, among the nodes some landmark reaches or is
               reached by, the one farthest along B from every landmark (a node no landmark
               reaches farthest of all: upstream of them); ties to the lowest index."""
    to, back = [], []
    if pick_from == "upstream":
        pick = int(np.random.default_rng(0).integers(cB.shape[0]))
    else:
        pick = 0
    for _ in range(k):
        to.append(csgraph.dijkstra(cB, directed=True, indices=pick, unweighted=True))
        back.append(csgraph.dijkstra(cP, directed=True, indices=pick, unweighted=True))
        if pick_from == "upstream":
            far = np.min([np.where(np.isfinite(t), t, 1e9) for t in to], axis=0)
            seen_ = np.any([np.isfinite(t) | np.isfinite(b) for t, b in zip(to, back)], axis=0)
            pick = int(np.argmax(np.where(seen_, far, -1.0)))
            continue
        near = np.min([np.where(np.isfinite(t) | np.isfinite(b), np.fmin(t, b), 1e9) for t, b in zip(to, back)], axis=0)
        pick = int(np.argmax(near))
    return np.array(to), np.array(back)


def alt_bound(to: np.ndarray, back: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """A lower bound (nc,) of the hops from the nearest of ``starts`` to each node, >= 0: the
    smallest over starts s of the largest over landmarks L of d(L, v) - d(L, s) (d(L, v) <= d(L, s)
    + d(s, v)) and d(s, L) - d(v, L) (d(s, L) <= d(s, v) + d(v, L)); inf where no start reaches v."""
    h = np.full(to.shape[1], INF)
    with np.errstate(invalid="ignore"):
        for s in starts:
            a = to - to[:, s][:, None]
            b = back[:, s][:, None] - back
            hs = np.concatenate([np.where(np.isnan(a), -INF, a), np.where(np.isnan(b), -INF, b)]).max(axis=0)
            h = np.minimum(h, hs)
    return np.maximum(h, 0.0)


def ball_sizes(hops: np.ndarray, top: int) -> np.ndarray:
    """(top + 1,) the number of nodes within 0, 1, ..., top hops, for hops (nc,) (inf: none): one
    count of each hop value and their running sum, not a pass over the nodes per radius."""
    h = hops[hops <= top].astype(np.int64)
    return np.cumsum(np.bincount(h, minlength=top + 1)[:top + 1])


def masked(M: sp.csr_matrix, keep: np.ndarray) -> sp.csr_matrix:
    """M with every synapse into or out of a dropped node removed (unit weights)."""
    c = M.tocoo()
    m = keep[c.row] & keep[c.col]
    return sp.csr_matrix((np.ones(int(m.sum())), (c.row[m], c.col[m])), shape=M.shape)


def counts(g, q: np.ndarray, lmax: float, alts: dict[int, tuple[np.ndarray, np.ndarray]], start, goal, conf, res) -> dict | None:
    """The neurons each search touches for one plan that reached (None for a plan that did not,
    or whose start came from the fallback group)."""
    if res.reason != "goal":
        return None
    num = g.numbering(goal.neurons)
    if num.ids is None:
        return None
    n = g.nc
    blocked = num.mask(goal.inhibited)
    keep = ~blocked if blocked.size else np.ones(n, bool)
    seeds, sw = num.local(goal.neurons), np.asarray(goal.seed_waves, np.float64)
    ok = keep[seeds]
    # g: multi-source hops with the seed waves as offsets (a source node n joined to each seed)
    Pm = masked(g.cP, keep)
    A = sp.csr_matrix((np.r_[Pm.data, sw[ok] + 1e-9], np.r_[Pm.indices, seeds[ok]],
                       np.r_[Pm.indptr, Pm.indptr[-1] + ok.sum()]), shape=(n + 1, n + 1))
    gw = np.round(csgraph.dijkstra(A, directed=True, indices=n)[:n])
    prim = num.local(start.neurons[:max(1, int(conf.start_group))])
    prim = prim[prim >= 0]
    D = gw[prim].min()
    if not np.isfinite(D) or gw[num.local(res.neurons[:1])[0]] != D:
        return None  # the start came from the fallback group: the wavefront ran to the end
    d = csgraph.dijkstra(masked(g.cB, keep), directed=True, indices=prim, unweighted=True, min_only=True)
    act = float((gw <= D).sum())
    out = dict(D=D, activated=act, shortest=(gw + d <= D).sum() / act)
    for (p, k), (to, back) in alts.items():
        out[f"alt_{p}{k}"] = (gw + alt_bound(to, back, prim) <= D).sum() / act
    hj = np.ceil(np.min(np.linalg.norm(q[:, None, :] - q[prim][None], axis=2), axis=1) / lmax - 1e-9)
    out["joints"] = (gw + hj <= D).sum() / act
    Di = int(D)
    fs, bs = ball_sizes(d, Di), ball_sizes(gw, Di)
    out["bidir_best"] = min(fs[a] + bs[Di - a] for a in range(Di + 1)) / act
    a = b = 0
    while a + b < Di:  # expand the side whose last level is smaller
        if fs[a] - (fs[a - 1] if a else 0) <= bs[b] - (bs[b - 1] if b else 0):
            a += 1
        else:
            b += 1
    out["bidir_frontier"] = (fs[a] + bs[b]) / act
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME with a CURRENT model")
    ap.add_argument("--e8", type=Path, default=None, help="a REACH_HOME where E8 ran")
    ap.add_argument("--tests", type=int, default=100)
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument("--landmarks", default="2,16", help="ALT's landmark counts")
    ap.add_argument("--picks", default="far,upstream", help="how ALT's landmarks are picked (landmarks())")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import e8_goals, e8_planner, e8_scene_pairs
    from bench_plan import load_tests
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.body import features
    from reach.shared.errors import ReachError
    from reach.shared.planning import goals
    from reach.shared.planning.modes import default as default_mode
    from reach.shared.planning.reach_planner import ReachPlanner

    seen: list = []
    plan_default = default_mode.plan_default

    def watched(B, start, goal, conf, scratch=None, record=False):
        res = plan_default(B, start, goal, conf, scratch, record)
        seen.append((start, goal, conf, res))
        return res

    default_mode.plan_default = watched  # DefaultMode.plan calls it by the module's name
    ks = [int(k) for k in a.landmarks.split(",")]
    picks = a.picks.split(",")
    cols = ["shortest", *[f"alt_{p}{k}" for p in picks for k in ks], "joints", "bidir_best", "bidir_frontier"]

    def measure(label: str, rp: ReachPlanner, run) -> list:
        seen.clear()
        run()
        g = rp.graph
        q = rp.model.decoded[rp.row(g.nodes), features.Q].astype(np.float64)
        r, c = g.cB.nonzero()
        steps = np.linalg.norm(q[r] - q[c], axis=1)
        lmax = float(steps.max())
        alts = {(p, k): landmarks(g.cB, g.cP, k, p) for p in picks for k in ks}
        got = [x for x in (counts(g, q, lmax, alts, *s) for s in seen) if x is not None]
        row = [label, len(got), f"{np.median([x['D'] for x in got]):.0f}", f"{np.median([x['activated'] for x in got]):.0f}"]
        row += [f"{np.median([x[k] for x in got]):.3f}" for k in cols]
        row.append(f"{np.median(steps):.4f} / {lmax:.3f}")
        print(row, flush=True)
        return row

    rows = []
    rp = ReachPlanner(store.load_model(a.home, None))
    _, G, Q = load_tests(a.home, None, a.tests)
    conf = config.load().plan

    def held_out():
        for k in range(len(G)):
            try:
                rp.plan(conf, target=G[k], start_joints=Q[k])
            except (ReachError, goals.Unreachable):
                pass

    rows.append(measure(f"{rp.model.version[-6:]}, held-out goals", rp, held_out))
    if a.e8 is not None:
        from reach.shared.evaluation import obstacle_scenes
        cfg, exp, seed, gs, qs = e8_goals(a.e8, "validation")
        mcfg, rp8 = e8_planner(a.e8, cfg, exp, "planner")
        for name in ("free", "pillar", "gap"):
            scene, pairs = e8_scene_pairs(cfg, exp, obstacle_scenes.by_name()["box" if name == "free" else name], gs, qs,
                                          a.pairs)

            def e8(scene=None if name == "free" else scene, pairs=pairs):
                for k in pairs:
                    try:
                        rp8.plan(mcfg.plan, target=gs.goal[k], start_joints=qs[gs.start_id[k]], scene=scene)
                    except (ReachError, goals.Unreachable):
                        pass

            rows.append(measure(f"E8 planner, {name}", rp8, e8))
    header = ["plans", "plans that reached", "D (hops) median", "wavefront: neurons activated, median",
              "shortest paths (a floor)", *[f"ALT, {k} landmarks, {p}" for p in picks for k in ks], "joint-space A*",
              "bidirectional, best split", "bidirectional, smaller frontier first",
              "a synapse's joint step, median / largest (rad)"]
    body = table(header, rows)
    print("\n" + body)
    write_section("search_bounds", body, dict(
        title="search_bounds (issue 14: what exact searches other than the wavefront would touch)",
        note=("Counts, not times: per plan that reached, the neurons a search giving the same plan would touch over "
              "the neurons the wavefront activates (g <= D), median over plans; the searches are described in "
              "benchmarks/measure_search_bounds.py. Held-out goals: the model's largest test set, babbled starts; E8: "
              f"the validation pairs (seed 1001), E8's settings, every ladder try that reached. ALT's landmarks "
              "on the map without obstacles, picked two ways (far, upstream: landmarks()).")))


if __name__ == "__main__":
    main()
