"""The learner service (python -m reach.services.learner): the three passes, on request and online.

    reach/learner/train     {dataset?: name (default: newest training set), latent_dim?, phi?,
                             resolution_factor?, variant?: lnr|fix|par, set?: ["section.key=value"]}
                            -> {version, metrics}   (the model is stored, made CURRENT, announced)
    reach/learner/model     {version?} -> the manifest of the current (or named) model
    reach/learner/progress  {stage, done, total} while training
    reach/learner/announce  {version, path, metrics, online: bool} when a new model is ready
Online bundle updates (paper VII): episodes announced by the babbler on reach/babbler/episode
update B of the current model by eq. 1 with the neurons fixed, every bundle.online_batch episodes.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from reach.services.common import store
from reach.services.common.pipeline import episodes_to_dataset, learn_and_store
from reach.services.common.cli_args import service_main
from reach.services.common.supervise import home_dir
from reach.services.common.zenoh_io import Service
from reach.shared.wire import codec, keys
from reach.shared import config
from reach.shared.errors import NotFound

TRAIN = codec.Schema(optional={
    "dataset": codec.Scalar(str), "latent_dim": codec.Scalar(int, lo=2, hi=10), "phi": codec.Scalar(int, lo=1, hi=50),
    "resolution_factor": codec.Scalar(float, lo=0.1, hi=20), "variant": codec.Scalar(str, ("lnr", "fix", "par")),
    "set": codec.Any_()})
MODEL = codec.Schema(optional={"version": codec.Scalar(str)})


def train_config(cfg: config.Config, req: dict) -> config.Config:
    ov = [f"ae.latent_dim={req['latent_dim']}"] if "latent_dim" in req else []
    ov += [f"bundle.phi={req['phi']}"] if "phi" in req else []
    ov += [f"map.resolution_factor={req['resolution_factor']}"] if "resolution_factor" in req else []
    ov += [f"bundle.variant={req['variant']}"] if "variant" in req else []
    extra = req.get("set") or []
    if not isinstance(extra, list) or not all(isinstance(x, str) for x in extra):
        raise codec.MessageError("set", "expected a list of 'section.key=value' strings")
    try:
        return config.override(cfg, ov + extra)
    except config.ConfigError as e:
        raise codec.MessageError("set", str(e)) from None


def build(cfg: config.Config) -> Service:
    svc = Service(cfg, "learner")
    home = home_dir(cfg)
    lock = threading.Lock()
    buffer: list[dict] = []

    def announce(version: str, metrics: dict, online: bool) -> None:
        svc.publish(keys.LEARNER_ANNOUNCE, dict(version=version, path=str(store.models_root(home) / version),
                                                metrics=_plain(metrics), online=online))

    def train(req: dict) -> dict:
        c = train_config(cfg, req)

        def progress(stage: str, frac: float) -> None:
            svc.publish(keys.LEARNER_PROGRESS, dict(stage=stage, done=int(frac * 100), total=100), reliable=False)

        with lock:
            version, metrics = learn_and_store(c, home, req.get("dataset"), progress)
        svc.log.info("model %s: %s neurons, %s synapses", version, metrics.get("n_neurons"), metrics.get("n_synapses"))
        announce(version, metrics, online=False)
        return dict(version=version, metrics=_plain(metrics))

    def manifest(req: dict) -> dict:
        try:
            return dict(manifest=store.model_manifest(home, req.get("version")))
        except FileNotFoundError as e:
            raise NotFound(str(e), code="no_model") from None

    def on_episode(ep: dict) -> None:
        if not cfg.bundle.online or store.current_version(home) is None:
            return
        buffer.append(ep)
        if len(buffer) >= cfg.bundle.online_batch:
            flush()

    def flush() -> None:
        from reach.shared.learning.learn import online_update
        eps = buffer[:]
        buffer.clear()
        with lock:
            model = store.load_model(home)
            t0 = time.perf_counter()
            new = online_update(model, episodes_to_dataset(eps, cfg.task.dt), config.from_dict(model.config))
            new.metrics["online_episodes"] = len(eps) + int(model.metrics.get("online_episodes", 0))
            store.save_model(home, new)
        svc.log.info("online update with %d episodes -> %s in %.2f s", len(eps), new.version, time.perf_counter() - t0)
        announce(new.version, new.metrics, online=True)

    svc.handle(keys.LEARNER_TRAIN, TRAIN, train)
    svc.handle(keys.LEARNER_MODEL, MODEL, manifest)
    svc.subscribe(keys.BABBLER_EPISODE, on_episode)
    return svc


def _plain(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out[k] = _plain(v)
        elif isinstance(v, (np.ndarray, list, tuple)):
            out[k] = np.asarray(v).tolist()
        elif isinstance(v, np.generic):
            out[k] = v.item()
        else:
            out[k] = v
    return out


def main() -> None:
    service_main("learner", "learn models from babbling", build, torch_threads=1)

if __name__ == "__main__":
    main()
