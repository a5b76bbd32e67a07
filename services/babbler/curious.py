"""A curious babbling run (issue 11): goals where competence grows fastest, measured with the
current model between batches (shared/babbling/interest.py), in this process.

Per batch of ``batch`` episodes:
1. the interest model draws each episode's goal region (uniformly in the first batch: nothing is
   known yet) and the goal within it, over the workspace around the arc (+-10 cm radially and in
   height, not only the arc);
2. with a model learnt (every batch after the first), the planner reaches for each goal from its
   start in the sim before the arm babbles there; minus the distance it ended at is the goal's
   competence, recorded in its region;
3. the oracle's babble towards each goal (the paper's starts, random via points) is executed in
   the sim and stored;
4. the model is learnt again from every episode so far (autoencoder, map and bundles: new regions
   need new neurons, which online bundle learning would not add).

The dataset is ``train-curious-s<S>-n<E>-seed<seed>``, packed after every batch; ``curious.json``
beside it keeps every batch's interest record (competences per region, progress, weights, the
model it was measured with), written atomically, so an interrupted run resumes at the first batch
it did not finish. Unlike the other strategies, episode i is not a pure function of (seed, i): its
goal depends on what the model had learnt.

    python -m reach.services.babbler.curious --episodes 2400 --starts 8 --batch 400
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from reach.services.babbler.run import episode_record
from reach.services.common import store
from reach.shared import config
from reach.shared.babbling import babble, interest
from reach.shared.config import Config

STREAM = 2  # third entropy word of a batch's region draw: default_rng([seed, first id, STREAM])


def dataset_name(starts: int, episodes: int, seed: int) -> str:
    return f"train-curious-s{starts}-n{episodes}-seed{seed}"


def competence(planner: Any, cfg: Config, sim: Any, specs: list[babble.EpisodeSpec]) -> np.ndarray:
    """(n,) m: where the current model's planned reach towards each spec's goal ended, from its
    start, executed in the sim (a goal it cannot plan for: inf, capped by the interest model)."""
    from reach.shared.planning.goals import Unreachable
    out = np.full(len(specs), np.inf)
    for k, s in enumerate(specs):
        try:
            p = planner.plan(cfg.plan, target=s.goal, start_joints=s.q_start)
        except Unreachable:
            continue
        ex = sim.execute(p.commands, start=p.commands[0, :5])
        out[k] = float(np.linalg.norm(ex.final_hand - s.goal))
    return out


def run_curious(cfg: Config, home: Path, episodes: int, starts: int, seed: int, batch: int = 400,
                progress: Callable[[str, int, int], None] | None = None) -> dict[str, Any]:
    """Babble ``episodes`` curious episodes from ``starts`` babbled starts; returns the record."""
    from reach.services.common.pipeline import learn_and_store
    from reach.shared.body.sim import Sim
    from reach.shared.planning.reach_planner import ReachPlanner

    name = dataset_name(starts, episodes, seed)
    ds = store.DatasetStore(home, name)
    rec_path = ds.root / "curious.json"
    record = json.loads(rec_path.read_text()) if rec_path.exists() else dict(
        dataset=name, episodes=episodes, starts=starts, seed=seed, batch=batch, batches=[])
    if (record["episodes"], record["starts"], record["seed"], record["batch"]) != (episodes, starts, seed, batch):
        raise ValueError(f"{rec_path}: a curious run with other parameters is stored there")
    ds.write_params(dict(kind="train", episodes=episodes, starts=starts, seed=seed, strategy="curious", batch=batch,
                         task=config.to_dict(cfg)["task"],
                         babble={k: v for k, v in config.to_dict(cfg)["babble"].items() if k in ("via_points", "via_sigma")}))
    space = interest.GoalSpace.around_arc(cfg)
    model = interest.Interest(space)
    for b in record["batches"]:
        model.competence = [list(c) for c in b["competence"]]
    sim = Sim(cfg)
    q_starts = babble.start_poses(cfg, starts)
    planner, version = None, record["batches"][-1]["model"] if record["batches"] else None
    if version is not None:
        planner = ReachPlanner(store.load_model(home, version), cfg.task.dt)
    done = ds.done_ids()
    t0 = time.monotonic()
    for b0 in range(len(record["batches"]) * batch, episodes, batch):
        ids = list(range(b0, min(b0 + batch, episodes)))
        if progress:
            progress("babble", b0, episodes)
        regions = model.choose(np.random.default_rng([seed, b0, STREAM]), len(ids))
        specs = babble.episodes_towards(cfg, seed, ids, q_starts,
                                        lambda k, rng: interest.sample_in(space, cfg, rng, regions[k:k + 1])[0])
        d = competence(planner, cfg, sim, specs) if planner is not None else None
        if d is not None:
            model.record(interest.region_of(space, cfg, np.array([s.goal for s in specs])), d)
        for s in specs:
            if s.episode_id not in done:
                ds.write_episode(episode_record(cfg, s, sim.execute(s.plan.cmd, start=s.q_start).as_dict()))
        ds.pack(cfg.task.dt)
        if progress:
            progress("learn", ids[-1] + 1, episodes)
        version, metrics = learn_and_store(cfg, home, name)
        planner = ReachPlanner(store.load_model(home, version), cfg.task.dt)
        finite = d[np.isfinite(d)] if d is not None else np.zeros(0)
        record["batches"].append(dict(
            first=b0, n=len(ids), model=version, regions=np.bincount(regions, minlength=space.n_regions).tolist(),
            measured_with=record["batches"][-1]["model"] if record["batches"] else None,
            median_distance_m=float(np.median(finite)) if finite.size else None,
            unplanned=int((~np.isfinite(d)).sum()) if d is not None else None,
            # a copy: the interest model's lists grow with the next batches, this batch's record must not
            competence=[list(c) for c in model.competence], **model.as_dict()))
        store.atomic_write(rec_path, json.dumps(record, indent=1).encode())
    record["seconds"] = round(time.monotonic() - t0, 1)
    return record


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=2400, help="episodes in all")
    ap.add_argument("--starts", type=int, default=8, choices=(1, 8), help="babbled start poses")
    ap.add_argument("--seed", type=int, default=None, help="babbling seed (default babble.seed)")
    ap.add_argument("--batch", type=int, default=400, help="episodes between two measurements of competence")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="configuration override")
    a = ap.parse_args(argv)
    from reach.services.common.supervise import home_dir
    cfg = config.override(config.load(), a.set)
    rec = run_curious(cfg, home_dir(cfg), a.episodes, a.starts, cfg.babble.seed if a.seed is None else a.seed,
                      a.batch, progress=lambda what, d, n: print(f"{what}: {d}/{n}", flush=True))
    for b in rec["batches"]:
        d = b["median_distance_m"]
        told = "-" if d is None else f"{100 * d:.2f} cm"
        print(f"batch {b['first']}..{b['first'] + b['n'] - 1}: median distance before babbling {told}, "
              f"most drawn region {int(np.argmax(b['regions']))}, model {b['model']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
