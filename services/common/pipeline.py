"""Workflows that several entry points share (the learner service, `reach learn --local`, the
evaluator's local backend): learn from a stored dataset and store the model; turn announced
babbling episodes into a Dataset. They read and write the run folder, hence here and not in shared/.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from reach.services.common import store
from reach.shared import config
from reach.shared.errors import NotFound
from reach.shared.learning.dataset import Dataset


class NoDataset(NotFound):
    """No training dataset is stored, or the one named cannot be loaded."""

    code = "no_dataset"


def learn_and_store(cfg: config.Config, home: Path, dataset: str | None,
                    progress: Callable[[str, float], None] | None = None) -> tuple[str, dict[str, Any]]:
    """Learn from a stored dataset (default: the newest training set), store the model
    atomically and make it CURRENT; returns (version, metrics with the model's path)."""
    from reach.shared.learning.learn import learn
    names = store.list_datasets(home, "train")
    if dataset is not None:
        store.check_name(dataset, "dataset")
    name = dataset or (names[0] if names else None)
    if name is None:
        raise NoDataset("no training dataset stored yet: run `reach babble` first", field="dataset")
    ds_store = store.DatasetStore(home, name)
    try:
        ds = ds_store.load()
    except (FileNotFoundError, store.DatasetError) as e:
        raise NoDataset(f"dataset {name!r}: {e}", field="dataset") from None
    model = learn(ds, cfg, progress=progress, checksum=ds_store.checksum())
    model.metrics.update(dataset=name, latent_dim=cfg.ae.latent_dim, phi=cfg.bundle.phi, variant=cfg.bundle.variant,
                         resolution_factor=cfg.map.resolution_factor)
    path = store.save_model(home, model)
    return model.version, dict(model.metrics, path=str(path))


def episodes_to_dataset(eps: list[dict[str, Any]], dt: float) -> Dataset:
    """A Dataset from episode messages (reach/babbler/episode: samples (T, 23), hand (T, 3),
    start_id, goal (3,) m, q_goal (5,) rad, seed, episode_id), in the given order; dt in s."""
    lens = [len(e["samples"]) for e in eps]
    return Dataset(np.concatenate([e["samples"] for e in eps]), np.concatenate([e["hand"] for e in eps]),
                   np.concatenate([[0], np.cumsum(lens)]).astype(np.int64),
                   np.array([int(e["start_id"]) for e in eps], np.int32), np.array([e["goal"] for e in eps]),
                   np.array([e["q_goal"] for e in eps]), np.array([int(e["seed"]) for e in eps], np.int64),
                   np.array([int(e["episode_id"]) for e in eps], np.int64), dt,
                   np.concatenate([e["elbow_wrist"] for e in eps]) if eps and all("elbow_wrist" in e for e in eps) else None)
