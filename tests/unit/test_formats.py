"""The formats on disk (README "Formats on disk"): a dataset babbled and packed through the store
and a model learned and saved through it, read back with plain numpy; every array's name, shape
and dtype must be the documented one (the tables below are that documentation's)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from reach.services.babbler.run import RunParams, run_local
from reach.services.common import store
from reach.shared import config
from reach.shared.learning.learn import learn

# name -> (shape in the symbols below, dtype). E episodes, R sample rows (sum of the episodes'
# lengths T), N neurons, Nc connected neurons, nnz synapses, d = |A'|, h1, h2 the hidden sizes.
DATASET = {  # data/<dataset>/dataset.npz
    "samples": (("R", 23), "float64"),
    "hand": (("R", 3), "float64"),
    "offsets": (("E+1",), "int64"),
    "start_id": (("E",), "int32"),
    "goal": (("E", 3), "float64"),
    "q_goal": (("E", 5), "float64"),
    "seed": (("E",), "int64"),
    "episode_id": (("E",), "int64"),
    "dt": ((), "float64"),
    "elbow_wrist": (("R", 6), "float64"),
}
EPISODE = {  # data/<dataset>/episodes/ep-<id>.npz
    "samples": (("T", 23), "float64"),
    "hand": (("T", 3), "float64"),
    "start_id": ((), "int64"),
    "goal": ((3,), "float64"),
    "q_goal": ((5,), "float64"),
    "seed": ((), "int64"),
    "episode_id": ((), "int64"),
    "elbow_wrist": (("T", 6), "float64"),
}
MODEL = {  # models/<version>/arrays.npz
    "norm_lo": ((23,), "float64"),
    "norm_hi": ((23,), "float64"),
    "W": (("N", "d+1"), "float32"),
    "res": (("d",), "float64"),
    "scale": ((), "float64"),
    "B_data": (("nnz",), "float32"),
    "B_indices": (("nnz",), "int32"),
    "B_indptr": (("N+1",), "int32"),
    "B_shape": ((2,), "int64"),
    "clock": ((), "float64"),
    "connected": (("Nc",), "int64"),
    "decoded": (("Nc", 23), "float32"),
    "hand": (("Nc", 3), "float32"),
    "body_error": (("Nc",), "float32"),
    "ae/encoder.0.shift": ((23,), "float32"),
    "ae/encoder.0.scale": ((23,), "float32"),
    "ae/encoder.1.weight": (("h1", 23), "float32"),
    "ae/encoder.1.bias": (("h1",), "float32"),
    "ae/encoder.3.weight": (("h2", "h1"), "float32"),
    "ae/encoder.3.bias": (("h2",), "float32"),
    "ae/encoder.5.weight": (("d", "h2"), "float32"),
    "ae/encoder.5.bias": (("d",), "float32"),
    "ae/decoder.0.weight": (("h2", "d"), "float32"),
    "ae/decoder.0.bias": (("h2",), "float32"),
    "ae/decoder.2.weight": (("h1", "h2"), "float32"),
    "ae/decoder.2.bias": (("h1",), "float32"),
    "ae/decoder.4.weight": ((23, "h1"), "float32"),
    "ae/decoder.4.bias": ((23,), "float32"),
    "ae/decoder.5.shift": ((23,), "float32"),
    "ae/decoder.5.scale": ((23,), "float32"),
}
DATASET_MANIFEST = {"name", "created", "n_episodes", "n_samples", "dataset_sha256", "params", "episodes"}
MODEL_MANIFEST = {"version", "config", "dataset_checksum", "ae_arch", "metrics", "arrays_sha256", "n_neurons",
                  "n_synapses", "n_connected", "created"}


def _shape(spec: tuple, sym: dict[str, int]) -> tuple[int, ...]:
    out = []
    for s in spec:
        if isinstance(s, int):
            out.append(s)
        else:
            name, _, plus = s.partition("+")
            out.append(sym[name] + int(plus or 0))
    return tuple(out)


def _check(path, table: dict, sym: dict[str, int]) -> None:
    with np.load(path) as z:
        assert sorted(z.files) == sorted(table), path
        for k, (shape, dtype) in table.items():
            assert (z[k].shape, str(z[k].dtype)) == (_shape(shape, sym), dtype), (path.name, k)


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    h = tmp_path_factory.mktemp("formats")
    cfg = config.load()
    s = run_local(cfg, h, RunParams("train", 6, 2, 5))  # the babbler's own path through the store
    ds = store.DatasetStore(h, s.dataset).load()
    small = config.load(overrides=["ae.latent_dim=3", "ae.hidden=[16,8]", "ae.epochs=3", "map.resolution_factor=2"])
    store.save_model(h, learn(ds, small, checksum=store.DatasetStore(h, s.dataset).checksum()))
    return h, s.dataset


def test_dataset_and_episodes_on_disk(home):
    h, name = home
    root = h / "data" / name
    man = json.loads((root / "manifest.json").read_text())
    assert set(man) == DATASET_MANIFEST and json.loads((root / "params.json").read_text()) == man["params"]
    sym = dict(E=man["n_episodes"], R=man["n_samples"])
    _check(root / "dataset.npz", DATASET, sym)
    eps = sorted((root / "episodes").glob("ep-*.npz"))
    assert [p.name for p in eps] == sorted(man["episodes"]) and len(eps) == sym["E"]
    with np.load(root / "dataset.npz") as z:
        lengths = np.diff(z["offsets"])
    for p, T in zip(eps, lengths):
        _check(p, EPISODE, dict(T=int(T)))


def test_model_on_disk(home):
    h, _ = home
    version = (h / "models" / "CURRENT").read_text().strip()
    root = h / "models" / version
    man = json.loads((root / "manifest.json").read_text())
    assert set(man) == MODEL_MANIFEST and man["version"] == version
    arch = man["ae_arch"]
    assert arch == {"dim": 23, "latent_dim": 3, "hidden": [16, 8]}
    sym = dict(N=man["n_neurons"], Nc=man["n_connected"], nnz=man["n_synapses"], d=arch["latent_dim"],
               h1=arch["hidden"][0], h2=arch["hidden"][1])
    _check(root / "arrays.npz", MODEL, sym)
