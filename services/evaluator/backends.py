"""The evaluator's backends: where an experiment babbles, learns, plans and executes. LocalBackend
does it all in this process through the functional core (fast); ServiceBackend through the real
services over Zenoh. Both call the same core with the same seeds, so they give the same numbers
(tests/service/test_evaluator.py); services/evaluator/experiments.py runs the methods on them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from reach.shared import config
from reach.shared.body import features
from reach.shared.config import Config
from reach.shared.errors import ReachError
from reach.shared.learning.dataset import Dataset
from reach.shared.planning import goals


class LocalBackend:
    """Everything in this process: run_local babbling, learn(), ReachPlanner, one Sim."""

    name = "local"

    def __init__(self, cfg: Config, home: Path):
        from reach.shared.body.sim import Sim
        self.cfg, self.home = cfg, Path(home)
        self.sim = Sim(cfg)
        self._learned: dict[tuple[str, str], Any] = {}  # (dataset, config) -> planner, this run's

    def dataset(self, kind: str, episodes: int, starts: int, seed: int) -> tuple[str, Dataset]:
        from reach.services.babbler.run import RunParams, run_local
        from reach.services.common.store import DatasetStore
        if kind == "train" and self.cfg.babble.strategy == "curious":  # learns between batches: in process
            from reach.services.babbler import curious
            name = curious.dataset_name(starts, episodes, seed)
            curious.run_curious(self.cfg, self.home, episodes, starts, seed)  # resumes; nothing to do when done
            return name, DatasetStore(self.home, name).load()
        p = RunParams.of(self.cfg, kind, episodes, starts, seed)  # training sets: babble.strategy
        store = DatasetStore(self.home, p.name())
        if not (store.root / "dataset.npz").exists():
            run_local(self.cfg, self.home, p)
        return p.name(), store.load()

    def learn(self, cfg: Config, dataset: str) -> Any:
        """A planner on a model learned from ``dataset`` with ``cfg``; the same (dataset, config)
        again in this run gets the same planner (E7a-c test one model per size on three sets;
        the service backend learns each again)."""
        import json
        from reach.services.common.pipeline import learn_and_store
        from reach.services.common import store
        from reach.shared.planning.reach_planner import ReachPlanner
        key = (dataset, json.dumps(config.to_dict(cfg), sort_keys=True, default=str))
        cache = self._learned
        if key in cache:
            return cache[key]
        version, _ = learn_and_store(cfg, self.home, dataset)
        handle = ReachPlanner(store.load_model(self.home, version), cfg.task.dt)
        if len(cache) >= 8:  # a few models at a time (a 2400-trajectory one holds about 0.5 GB)
            cache.pop(next(iter(cache)))
        cache[key] = handle
        return handle

    def plan(self, handle: Any, conf: config.PlanConf, target: np.ndarray, q0: np.ndarray,
             scene: Any = None) -> dict[str, Any]:
        try:
            rp = handle.plan(conf, target=target, start_joints=q0, scene=scene)
        except goals.Unreachable as e:
            return dict(error="unreachable", message=str(e))
        except ReachError as e:  # with obstacles: no goal or start neuron left outside them
            if scene is None:
                raise
            return dict(error=e.code, message=str(e))
        return dict(reached=rp.reached, reason=rp.reason, steps=rp.steps, commands=rp.commands, predicted_hand=rp.predicted_hand,
                    path_q=rp.planned_q, path_latent=rp.path_latent, model=handle.model.version,
                    timing_ms=dict(rp.timing_ms), inhibited=rp.inhibited)

    def execute(self, cmd: np.ndarray, start: np.ndarray, scene: Any = None) -> dict[str, Any]:
        if scene is None:
            ex = self.sim.execute(cmd, start=start)
            return dict(hand=ex.hand, final_hand=ex.final_hand, q=ex.samples[:, features.Q], final_q=ex.final_q)
        ex = self.sim.execute_in(scene, cmd, start=start)  # that execution only, as the sim service does
        return dict(hand=ex.hand, final_hand=ex.final_hand, q=ex.samples[:, features.Q], final_q=ex.final_q,
                    **ex.contact_report())

    def recorded_plan(self, handle: Any, conf: config.PlanConf, target: np.ndarray, q0: np.ndarray) -> tuple:
        """The plan again with record=True (its beta trace), for the recording only: (planner, ReachPlan)."""
        return handle, handle.plan(conf, target=target, start_joints=q0, record=True)

    def model_norm(self, handle: Any) -> tuple[np.ndarray, np.ndarray]:
        m = handle.model
        return m.norm_lo[features.CMD_Q], m.norm_hi[features.CMD_Q]

    def model_metrics(self, handle: Any) -> dict[str, Any]:
        return dict(handle.model.metrics)

    def corrector(self, handle: Any, cfg: Config) -> Any:
        from reach.shared.planning.corrections import Corrector
        return Corrector(handle.model, cfg.correct, cfg.task.dt)


class ServiceBackend:
    """Through the real services: babbler, learner, planner and a sim, over Zenoh."""

    name = "services"

    def __init__(self, cfg: Config, home: Path, session: Any, sim: int = 0, progress=None):
        self.cfg, self.home, self.session, self.sim_id = cfg, Path(home), session, sim

    def _call(self, key: str, msg: dict, timeout: float) -> dict:
        from reach.services.common.zenoh_io import call
        return call(self.session, key, msg, timeout=timeout)

    def dataset(self, kind: str, episodes: int, starts: int, seed: int) -> tuple[str, Dataset]:
        from reach.services.common.store import DatasetStore
        from reach.shared.wire import keys
        from reach.services.babbler.run import RunParams
        p = RunParams.of(self.cfg, kind, episodes, starts, seed)  # training sets: babble.strategy
        req = dict(episodes=episodes, starts=starts, seed=seed, kind=kind)
        if kind == "train":
            req.update(strategy=p.strategy, chain_length=p.chain_length, curious_batch=self.cfg.babble.curious_batch)
        out = self._call(keys.BABBLER_RUN, req, 6 * 3600)
        return out["dataset"], DatasetStore(self.home, out["dataset"]).load()

    def learn(self, cfg: Config, dataset: str) -> Any:
        from reach.shared.wire import keys
        sets = config.changed(self.cfg, cfg, ("ae", "map", "bundle"))
        out = self._call(keys.LEARNER_TRAIN, dict(dataset=dataset, set=sets), 3600)
        from reach.services.common import store
        return dict(version=out["version"], manifest=store.model_manifest(self.home, out["version"]))

    def plan(self, handle: Any, conf: config.PlanConf, target: np.ndarray, q0: np.ndarray,
             scene: Any = None) -> dict[str, Any]:
        from reach.shared.wire import codec, keys
        params = {f.name: getattr(conf, f.name) for f in dataclasses.fields(conf)}
        # record=False: the evaluator logs its own per-test view; the map activity of
        # thousands of plans would swamp the recording (about 1.2 MB a plan)
        # pinned to the handle's model: E8 plans with two models of one run (planner, planner-arm)
        msg = dict(goal={"target": target}, start={"joints": q0}, params=params, record=False,
                   model=handle["version"])
        if scene is not None:
            msg.update(scene.to_dict())
        try:
            out = self._call(keys.PLANNER_PLAN, msg, 60)
        except codec.RemoteError as e:
            if e.code == "unreachable" or (scene is not None and e.field == "obstacles"):
                return dict(error=e.code, message=e.message)
            raise
        if out["model"] != handle["version"]:
            raise RuntimeError(f"planner answered with model {out['model']}, expected {handle['version']}")
        return dict(reached=out["reached"], reason=out.get("reason"), steps=out["steps"], commands=out["commands"], path_q=out["path_q"],
                    predicted_hand=out["predicted_hand"], path_latent=out["path_latent"], model=out["model"],
                    timing_ms=out["timing_ms"])

    def execute(self, cmd: np.ndarray, start: np.ndarray, scene: Any = None) -> dict[str, Any]:
        from reach.shared.wire import keys
        msg = dict(cmd=cmd, start=start)
        if scene is not None:
            msg.update(scene.to_dict())
        ex = self._call(keys.sim(self.sim_id, "execute"), msg, 60)
        out = dict(hand=ex["hand"], final_hand=ex["final_hand"], q=ex["samples"][:, features.Q], final_q=ex["final_q"])
        if scene is not None:
            out.update({k: ex[k] for k in ("contacts", "first_contact_s", "max_penetration_m", "contact_links")})
        return out

    def recorded_plan(self, handle: Any, conf: config.PlanConf, target: np.ndarray, q0: np.ndarray) -> tuple:
        """The plan made again in this process with record=True on the same stored model, for the
        recording only (the planner's reply carries no beta trace): (planner, ReachPlan)."""
        from reach.services.common import store
        from reach.shared.planning.reach_planner import ReachPlanner
        cached = getattr(self, "_recorded_planner", None)
        if cached is None or cached[0] != handle["version"]:
            cached = (handle["version"], ReachPlanner(store.load_model(self.home, handle["version"]), self.cfg.task.dt))
            self._recorded_planner = cached
        return cached[1], cached[1].plan(conf, target=target, start_joints=q0, record=True)

    def model_norm(self, handle: Any) -> tuple[np.ndarray, np.ndarray]:
        from reach.services.common import store
        m = store.load_model(self.home, handle["version"])
        return m.norm_lo[features.CMD_Q], m.norm_hi[features.CMD_Q]

    def model_metrics(self, handle: Any) -> dict[str, Any]:
        return dict(handle["manifest"]["metrics"])

    def corrector(self, handle: Any, cfg: Config) -> Any:
        """The corrector on the stored model (the robot's side; the sim executes over Zenoh)."""
        from reach.services.common import store
        from reach.shared.planning.corrections import Corrector
        return Corrector(store.load_model(self.home, handle["version"]), cfg.correct, cfg.task.dt)
