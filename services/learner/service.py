"""The learner service: the three passes, on request and online.

    reach/learner/train     {dataset?: name (default: newest training set), latent_dim?, phi?,
                             resolution_factor?, variant?: lnr|fix|par, set?: ["section.key=value"]}
                            -> {version, metrics}   (the model is stored, made CURRENT, announced)
    reach/learner/model     {version?} -> the manifest of the current (or named) model
    reach/learner/progress  {stage, done, total} while training
    reach/learner/announce  {version, path, metrics, online: bool} when a new model is ready
Online bundle updates (paper VII): episodes announced by the babbler on reach/babbler/episode
update B of the current model by eq. 1 with the neurons fixed, every bundle.online_batch episodes
(but a curious run's, ``online: false``: it relearns the model after each batch itself).
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from reach.services.common import store
from reach.services.common.pipeline import episodes_to_dataset, learn_and_store
from reach.services.common.service import Port, Service
from reach.services.common.supervise import home_dir
from reach.shared import config
from reach.shared.errors import NotFound
from reach.shared.wire import codec, keys

# the fields that set configuration keys are typed and bounded by the config itself
TRAIN = codec.Schema(optional={"dataset": codec.Scalar(str), **codec.schema_of_keys(config.LEARN_FLAGS),
                               "set": codec.Any_()})
MODEL = codec.Schema(optional={"version": codec.Scalar(str)})


def train_config(cfg: config.Config, req: dict[str, Any]) -> config.Config:
    """``cfg`` with a train request's overrides; MessageError (field ``set``) for bad ones."""
    ov = config.flag_overrides(req)
    extra = req.get("set") or []
    if not isinstance(extra, list) or not all(isinstance(x, str) for x in extra):
        raise codec.MessageError("set", "expected a list of 'section.key=value' strings")
    try:
        return config.override(cfg, ov + extra)
    except config.ConfigError as e:
        raise codec.MessageError("set", str(e)) from None


def plain(d: dict[str, Any]) -> dict[str, Any]:
    """Metrics with numpy values as plain lists and numbers (they travel inside JSON-like maps)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out[k] = plain(v)
        elif isinstance(v, (np.ndarray, list, tuple)):
            out[k] = np.asarray(v).tolist()
        elif isinstance(v, np.generic):
            out[k] = v.item()
        else:
            out[k] = v
    return out


class LearnerService(Service):
    name = "learner"
    description = "learn models from babbling"
    torch_threads = 1

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        return {keys.LEARNER_TRAIN: (TRAIN, "train"), keys.LEARNER_MODEL: (MODEL, "manifest")}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        return {keys.LEARNER_PROGRESS: "{stage, done, total: 100} while training (may drop)",
                keys.LEARNER_ANNOUNCE: "{version, path, metrics, online: bool} when a new model is CURRENT"}

    @classmethod
    def subscribes(cls, instance: str) -> dict[str, str]:
        return {keys.BABBLER_EPISODE: "on_episode"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.home = home_dir(cfg)
        self.lock = threading.Lock()  # one learning pass at a time: train or an online update
        self.buffer: list[dict[str, Any]] = []

    def start(self) -> None:
        # a learner killed mid-write left its temporary folder; the stored models are whole
        for p in store.remove_partial_models(self.home):
            self.log.warning("removed %s: a model write that never finished", p.name)

    def announce(self, version: str, metrics: dict[str, Any], online: bool) -> None:
        self.port.publish(keys.LEARNER_ANNOUNCE, dict(version=version, path=str(store.models_root(self.home) / version),
                                                      metrics=plain(metrics), online=online))

    def train(self, req: dict[str, Any]) -> dict[str, Any]:
        c = train_config(self.cfg, req)

        def progress(stage: str, frac: float) -> None:
            self.port.publish(keys.LEARNER_PROGRESS, dict(stage=stage, done=int(frac * 100), total=100), reliable=False)

        with self.lock:
            version, metrics = learn_and_store(c, self.home, req.get("dataset"), progress)
        self.log.info("model %s: %s neurons, %s synapses", version, metrics.get("n_neurons"), metrics.get("n_synapses"))
        self.announce(version, metrics, online=False)
        return dict(version=version, metrics=plain(metrics))

    def manifest(self, req: dict[str, Any]) -> dict[str, Any]:
        if req.get("version") is not None:
            store.check_name(req["version"], "version")
        try:
            return dict(manifest=store.model_manifest(self.home, req.get("version")))
        except FileNotFoundError as e:
            raise NotFound(str(e), code="no_model", field="version") from None

    def on_episode(self, ep: dict[str, Any]) -> None:
        # online: false: a curious run's episode; that run relearns the whole model after each batch
        if not self.cfg.bundle.online or ep.get("online") is False or store.current_version(self.home) is None:
            return
        self.buffer.append(ep)
        if len(self.buffer) >= self.cfg.bundle.online_batch:
            self.flush()

    def flush(self) -> None:
        """Update B of the current model with the buffered episodes (paper VII); announce it."""
        from reach.shared.learning.learn import online_update
        eps = self.buffer[:]
        self.buffer.clear()
        with self.lock:
            model = store.load_model(self.home)
            t0 = time.perf_counter()
            new = online_update(model, episodes_to_dataset(eps, self.cfg.task.dt), config.from_dict(model.config))
            new.metrics["online_episodes"] = len(eps) + int(model.metrics.get("online_episodes", 0))
            store.save_model(self.home, new)
        self.log.info("online update with %d episodes -> %s in %.2f s", len(eps), new.version, time.perf_counter() - t0)
        self.announce(new.version, new.metrics, online=True)
