"""A curious babbling run (issue 11): goals where competence grows fastest, measured with the
current model between batches (shared/babbling/interest.py).

Per batch of ``babble.curious_batch`` episodes:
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

The loop is one function, :func:`run_curious`; what executes, learns and measures are its
``Steps``: :class:`LocalSteps` does all in this process (a Sim, ``learn_and_store``, a
ReachPlanner: ``reach babble --local``, the evaluator's local backend), the babbler service's
steps (services/babbler/curious_services.py) ask the sims, the learner and the planner over Zenoh.

The dataset is ``train-curious-s<S>-n<E>-seed<seed>``, packed after every batch; ``curious.json``
beside it keeps every batch's interest record (competences per region, progress, weights, the
model it was measured with), written atomically, so an interrupted run resumes at the first batch
it did not finish (its stored episodes are not executed again). Unlike the other strategies,
episode i is not a pure function of (seed, i): its goal depends on what the model had learnt.

    python -m reach.services.babbler.curious --episodes 2400 --starts 8 --batch 400
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

from reach.services.common import store
from reach.shared import config
from reach.shared.babbling import babble, interest
from reach.shared.config import Config
from reach.shared.errors import BadRequest

STREAM = 2  # third entropy word of a batch's region draw: default_rng([seed, first id, STREAM])


def dataset_name(starts: int, episodes: int, seed: int) -> str:
    return f"train-curious-s{starts}-n{episodes}-seed{seed}"


class Steps(Protocol):
    """What a curious run does outside its loop."""

    def babble(self, ds: store.DatasetStore, specs: list[babble.EpisodeSpec]) -> None:
        """Execute every spec in the sim and store its episode in ``ds`` (atomically)."""

    def learn(self, dataset: str) -> str:
        """Learn a model from the packed ``dataset``, store it; its version."""

    def competence(self, version: str, specs: list[babble.EpisodeSpec]) -> np.ndarray:
        """(n,) m: where the planned reach of model ``version`` towards each spec's goal, from its
        start, ended in the sim (inf where it cannot plan: the interest model caps it)."""


class LocalSteps:
    """The steps in this process: one Sim, ``learn_and_store``, a ReachPlanner per version."""

    def __init__(self, cfg: Config, home: Path):
        self.cfg, self.home = cfg, Path(home)
        self._sim: Any = None
        self._planner: tuple[str, Any] | None = None  # (version, ReachPlanner): the latest only

    def sim(self) -> Any:
        from reach.shared.body.sim import Sim
        if self._sim is None:  # made at the first use: a finished run resumed does nothing
            self._sim = Sim(self.cfg)
        return self._sim

    def babble(self, ds: store.DatasetStore, specs: list[babble.EpisodeSpec]) -> None:
        from reach.services.babbler.run import episode_record
        for s in specs:
            ds.write_episode(episode_record(self.cfg, s, self.sim().execute(s.plan.cmd, start=s.q_start).as_dict()))

    def learn(self, dataset: str) -> str:
        from reach.services.common.pipeline import learn_and_store
        return learn_and_store(self.cfg, self.home, dataset)[0]

    def competence(self, version: str, specs: list[babble.EpisodeSpec]) -> np.ndarray:
        from reach.shared.planning.goals import Unreachable
        from reach.shared.planning.reach_planner import ReachPlanner
        if self._planner is None or self._planner[0] != version:
            self._planner = (version, ReachPlanner(store.load_model(self.home, version), self.cfg.task.dt))
        planner = self._planner[1]
        out = np.full(len(specs), np.inf)
        for k, s in enumerate(specs):
            try:
                p = planner.plan(self.cfg.plan, target=s.goal, start_joints=s.q_start)
            except Unreachable:
                continue
            ex = self.sim().execute(p.commands, start=p.commands[0, :5])
            out[k] = float(np.linalg.norm(ex.final_hand - s.goal))
        return out


def load_record(ds: store.DatasetStore, episodes: int, starts: int, seed: int, batch: int) -> dict[str, Any]:
    """The run's record: the stored one (BadRequest naming babble.curious_batch, or the dataset, when
    it was made with other parameters) or a new one."""
    path = ds.root / "curious.json"
    if not path.exists():
        return dict(dataset=ds.name, episodes=episodes, starts=starts, seed=seed, batch=batch, batches=[])
    record = json.loads(path.read_text())
    if record["batch"] != batch:
        raise BadRequest(f"babble.curious_batch: {ds.name} was babbled with batches of {record['batch']} "
                         f"episodes, not {batch}", field="babble.curious_batch")
    if (record["episodes"], record["starts"], record["seed"]) != (episodes, starts, seed):
        raise BadRequest(f"dataset {ds.name}: a curious run with other parameters is stored there", field="dataset")
    return record


def run_curious(cfg: Config, home: Path, episodes: int, starts: int, seed: int, batch: int | None = None,
                progress: Callable[[str, int, int], None] | None = None, steps: Steps | None = None) -> dict[str, Any]:
    """Babble ``episodes`` curious episodes from ``starts`` babbled starts in batches of ``batch``
    (None: babble.curious_batch) with ``steps`` (None: LocalSteps); returns the record."""
    batch = cfg.babble.curious_batch if batch is None else batch
    steps = LocalSteps(cfg, home) if steps is None else steps
    name = dataset_name(starts, episodes, seed)
    ds = store.DatasetStore(home, name)
    record = load_record(ds, episodes, starts, seed, batch)
    ds.write_params(dict(kind="train", episodes=episodes, starts=starts, seed=seed, strategy="curious", batch=batch,
                         task=config.to_dict(cfg)["task"],
                         babble={k: v for k, v in config.to_dict(cfg)["babble"].items() if k in ("via_points", "via_sigma")}))
    ds.repair()  # a crash's temporary files and broken episodes: redone
    space = interest.GoalSpace.around_arc(cfg)
    model = interest.Interest(space)
    for b in record["batches"]:
        model.competence = [list(c) for c in b["competence"]]
    q_starts = babble.start_poses(cfg, starts)
    version = record["batches"][-1]["model"] if record["batches"] else None
    done = ds.done_ids()
    t0 = time.monotonic()
    for b0 in range(len(record["batches"]) * batch, episodes, batch):
        ids = list(range(b0, min(b0 + batch, episodes)))
        if progress:
            progress("babble", b0, episodes)
        regions = model.choose(np.random.default_rng([seed, b0, STREAM]), len(ids))
        specs = babble.episodes_towards(cfg, seed, ids, q_starts,
                                        lambda k, rng: interest.sample_in(space, cfg, rng, regions[k:k + 1])[0])
        d = steps.competence(version, specs) if version is not None else None
        if d is not None:
            model.record(interest.region_of(space, cfg, np.array([s.goal for s in specs])), d)
        steps.babble(ds, [s for s in specs if s.episode_id not in done])
        ds.pack(cfg.task.dt)
        if progress:
            progress("learn", ids[-1] + 1, episodes)
        measured_with, version = version, steps.learn(name)
        finite = d[np.isfinite(d)] if d is not None else np.zeros(0)
        record["batches"].append(dict(
            first=b0, n=len(ids), model=version, regions=np.bincount(regions, minlength=space.n_regions).tolist(),
            measured_with=measured_with, median_distance_m=float(np.median(finite)) if finite.size else None,
            unplanned=int((~np.isfinite(d)).sum()) if d is not None else None,
            # a copy: the interest model's lists grow with the next batches, this batch's record must not
            competence=[list(c) for c in model.competence], **model.as_dict()))
        store.atomic_write(ds.root / "curious.json", json.dumps(record, indent=1).encode())
    record["seconds"] = round(time.monotonic() - t0, 1)
    return record


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=2400, help="episodes in all")
    ap.add_argument("--starts", type=int, default=8, choices=(1, 8), help="babbled start poses")
    ap.add_argument("--seed", type=int, default=None, help="babbling seed (default babble.seed)")
    ap.add_argument("--batch", type=int, default=None,
                    help="episodes between two measurements of competence (default babble.curious_batch)")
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
