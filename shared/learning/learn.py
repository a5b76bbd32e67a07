"""The learner's three passes over babbled episodes (paper V, section VI first paragraphs), pure.

``learn(ds, cfg)``:
1. normalise the 23 features (29 with ae.vision = arm) min-max over the dataset, train the autoencoder (pass 1, IV-A);
2. encode every point, u = z * scale into the unit ball, res = medRes(u) * resolution_factor
   (eq. 5), centres = every point's grid cell and its +-neighbours (V-B), W = augment(C) (eq. 4);
3. fire the top-phi neurons of every point, co-activations of consecutive points (Alg. 1),
   integrate eq. 1 over babbling time into B (post x pre, shared/learning/model.py), F = B^T (eq. 2);
then decode the connected neurons once for planning.

``warm_up()`` (re-exported from shared.autoencoder) pays torch's ~1.5 s of lazy imports once.

``online_update(model, ds_new, cfg)`` keeps the neurons and the autoencoder and continues eq. 1
from ``model.B`` at ``model.clock``. ``encode_states`` and ``decode_neurons`` go into and out of the
map through a small per-process cache (the torch autoencoder rebuilt once per model version); the
planner owns its own ``shared.learning.encoder.Encoder`` instead.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import threading
import time
from collections import OrderedDict
from typing import Any, Callable

import numpy as np
import torch

from reach.shared.body import arm, features
from reach.shared.learning.autoencoder import (Autoencoder, MinMax, ae_from_numpy, decode, encode, epochs_for, fit_minmax, state_to_numpy,
    train_autoencoder, warm_up)
from reach.shared.learning.body_error import body_error, predicted_points
from reach.shared.learning.bundles import accumulate, bundle_events, connected_neurons, sample_times
from reach.shared.config import Config, to_dict
from reach.shared.learning.dataset import Dataset
from reach.shared.learning.encoder import Encoder
from reach.shared.learning import forward_model
from reach.shared.learning.model import Model, connected_rows
from reach.shared.learning.neural_map import (NeuralMap, augment, centres_of, default_scale, expand_cells, grid_cells, med_res, to_unit, unique_rows)

Progress = Callable[[str, float], None]
__all__ = ["learn", "online_update", "encode_states", "decode_neurons", "neural_map", "warm_up"]


def _version(checksum: str, cfg_dict: dict[str, Any], salt: str) -> str:
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    h = hashlib.sha1(f"{checksum}|{json.dumps(cfg_dict, sort_keys=True)}|{salt}|{time.time_ns()}".encode())
    return f"m-{stamp}-{h.hexdigest()[:6]}"


def _decode_connected(ae: Autoencoder, mm: MinMax, W: np.ndarray, connected: np.ndarray,
                      scale: float) -> tuple[np.ndarray, np.ndarray]:
    """decoded (Nc, 23) (29: ae.vision = arm) float32 in physical units and hand (Nc, 3) float32 in
    the chest frame."""
    Z = W[connected, 1:].astype(np.float64) / scale  # drop the pseudo-feature, back to z
    decoded = mm.invert(decode(ae, Z)).astype(np.float32)
    hand = arm.head_to_chest(decoded[:, features.VISION].astype(np.float64)).astype(np.float32)
    return decoded, hand


def _bundle_pass(nmap: NeuralMap, X: np.ndarray, episode_of_row: np.ndarray, t: np.ndarray,
                 t_end: float, cfg: Config, B0=None, t0: float = 0.0) -> tuple[Any, dict[str, Any], np.ndarray]:
    """(B, stats, the neurons each sample fired (K, phi) int64)."""
    stats: dict[str, Any] = {}
    tic = time.perf_counter()
    idx, _ = nmap.firing(X, cfg.bundle.phi)
    stats["seconds_firing"] = time.perf_counter() - tic
    tic = time.perf_counter()
    ev = bundle_events(idx, episode_of_row, t, cfg.bundle.phi, cfg.bundle.variant)
    B = accumulate(ev, nmap.n, cfg.bundle.eta_D, cfg.bundle.tau_D, t_end, B0=B0, t0=t0, stats=stats)
    stats["seconds_bundles"] = time.perf_counter() - tic
    return B, stats, idx


def learn(ds: Dataset, cfg: Config, progress: Progress | None = None, checksum: str = "") -> Model:
    """Run the three passes on ``ds`` with ``cfg``; ``progress(stage, fraction)`` with stages
    autoencoder, map, bundles, decode (fraction in [0, 1], 1.0 when a stage ends)."""
    prog = progress or (lambda stage, frac: None)
    torch.set_num_threads(max(1, cfg.ae.threads))
    t_all = time.perf_counter()
    metrics: dict[str, Any] = {}
    ep = ds.episode_index()

    # Pass 1: normalisation and the autoencoder.
    tic = time.perf_counter()
    A = ds.states(cfg.ae.vision)  # (sum T, 23), or 29 with the elbow and wrist (features.py)
    mm = fit_minmax(A)
    Xn = mm.apply(A)
    planned = epochs_for(int(len(Xn) * (1.0 - cfg.ae.val_fraction - cfg.ae.test_fraction)), cfg.ae)
    ae, report = train_autoencoder(Xn, ep, cfg.ae, lambda e, v: prog("autoencoder", min(0.99, e / planned)))
    prog("autoencoder", 1.0)
    metrics["seconds_autoencoder"] = time.perf_counter() - tic

    # Pass 2: the neural map.
    tic = time.perf_counter()
    d = cfg.ae.latent_dim
    scale = default_scale(d, cfg.map.ball_margin)
    U = to_unit(encode(ae, Xn), scale)
    res = med_res(U, ep) * cfg.map.resolution_factor
    occupied = unique_rows(grid_cells(U, res))
    nmap = NeuralMap.from_centres(centres_of(expand_cells(occupied, cfg.map.neighbours), res))
    X = augment(U)
    _ = nmap.tree
    metrics["seconds_map"] = time.perf_counter() - tic
    prog("map", 1.0)

    # Pass 3: bundles (Alg. 1, eq. 1) over babbling time.
    t, clock = sample_times(len(ds.samples), ds.dt)
    B, stats, fired = _bundle_pass(nmap, X, ep, t, clock, cfg)
    metrics.update(stats)
    prog("bundles", 1.0)

    tic = time.perf_counter()
    connected = connected_neurons(B)
    decoded, hand = _decode_connected(ae, mm, nmap.W, connected, scale)
    err = body_error(A, fired, connected, predicted_points(decoded, hand, cfg.ae.vision), cfg.ae.vision)
    metrics["seconds_decode"] = time.perf_counter() - tic
    prog("decode", 1.0)
    fm_state = fm_body = None
    if cfg.ae.body_model == "forward":  # joints -> the seen body, then that body at each neuron's joints
        fm_state, metrics["forward_model"] = forward_model.fit(A, ep, cfg.ae.vision, forward_conf(cfg))
        fm_body = forward_model.neuron_bodies(fm_state, decoded)

    cfg_dict = to_dict(cfg)
    metrics.update(
        test_rmse=float(report["test_rmse"]),
        test_explained_variance=float(report["test_explained_variance"]),
        n_neurons=int(nmap.n), n_connected=int(len(connected)), n_synapses=int(B.nnz),
        n_cells_occupied=int(len(occupied)), res=[float(r) for r in res], scale=float(scale),
        n_episodes=int(ds.n_episodes), n_rows=int(len(ds.samples)), ae=report,
        seconds_total=time.perf_counter() - t_all,
    )
    model = Model(
        version=_version(checksum, cfg_dict, f"{B.nnz}"), config=cfg_dict, dataset_checksum=checksum,
        norm_lo=mm.lo.astype(np.float64), norm_hi=mm.hi.astype(np.float64), ae_arch=ae.arch,
        ae_state=state_to_numpy(ae), W=nmap.W, res=np.asarray(res, np.float64), scale=float(scale),
        B=B, clock=float(clock), connected=connected, decoded=decoded, hand=hand, metrics=metrics,
        body_error=err, forward_state=fm_state, forward_body=fm_body)
    _remember(model, ae, mm, nmap)
    return model


def forward_conf(cfg: Config) -> forward_model.ForwardConf:
    """The forward model's training from the ae section (its seed and threads are the autoencoder's)."""
    return forward_model.ForwardConf(hidden=cfg.ae.forward_hidden, updates=cfg.ae.forward_updates,
                                     seed=cfg.ae.seed, threads=max(1, cfg.ae.threads))


def online_update(model: Model, ds_new: Dataset, cfg: Config, checksum: str = "") -> Model:
    """Online bundle learning: fire ``ds_new``'s episodes on the existing map with the existing
    normalisation and autoencoder, continue eq. 1 from model.B at model.clock (cfg.bundle's phi,
    variant, eta_D, tau_D), recompute connected / decoded / hand; a new version. Learning ds1 then
    online_update(ds2) gives the same B as learning ds1 + ds2 on the same neurons."""
    t_all = time.perf_counter()
    torch.set_num_threads(max(1, cfg.ae.threads))
    ae, mm, nmap = _cached(model)
    vision = features.vision_of(len(model.norm_lo))
    A = ds_new.states(vision)
    X = encode_states(model, A)
    t, clock = sample_times(len(ds_new.samples), ds_new.dt, model.clock)
    B, stats, fired = _bundle_pass(nmap, X, ds_new.episode_index(), t, clock, cfg, B0=model.B, t0=model.clock)
    tic = time.perf_counter()
    connected = connected_neurons(B)
    decoded, hand = _decode_connected(ae, mm, nmap.W, connected, model.scale)
    err = None
    if model.body_error is not None and len(connected):  # the old samples' error on the new rows, then the new samples'
        # a neuron whose synapses all decayed below float32 (accumulate) leaves the connected set and
        # its old error with it; one that joins it fired in these samples (it has a synapse from them),
        # and what older samples it fired for is not kept
        prior = np.zeros(len(connected))
        rows, kept = connected_rows(connected, model.connected)
        prior[rows[kept]] = model.body_error[kept]
        err = body_error(A, fired, connected, predicted_points(decoded, hand, vision), vision, prior)
    # the forward model is kept, as the autoencoder is; its body is predicted at the new rows' joints
    fm_body = None if model.forward_state is None else forward_model.neuron_bodies(model.forward_state, decoded)
    cfg_dict = dict(model.config)
    cfg_dict["bundle"] = to_dict(cfg)["bundle"]
    metrics = dict(model.metrics)
    metrics.update({k: v for k, v in stats.items() if k.startswith("seconds_")})
    metrics.update(seconds_decode=time.perf_counter() - tic, n_connected=int(len(connected)),
                   n_synapses=int(B.nnz), n_episodes=int(model.metrics.get("n_episodes", 0)) + ds_new.n_episodes,
                   n_rows=int(model.metrics.get("n_rows", 0)) + len(ds_new.samples),
                   online_updates=int(model.metrics.get("online_updates", 0)) + 1,
                   online_last={"n_episodes": ds_new.n_episodes, "n_events": stats.get("n_events", 0),
                                "seconds_total": time.perf_counter() - t_all, "from_version": model.version})
    ck = f"{model.dataset_checksum}+{checksum}" if checksum else model.dataset_checksum
    new = dataclasses.replace(model, version=_version(ck, cfg_dict, f"{model.version}|{B.nnz}"), config=cfg_dict,
                              dataset_checksum=ck, B=B, clock=float(clock), connected=connected,
                              decoded=decoded, hand=hand, metrics=metrics, body_error=err, forward_body=fm_body)
    _remember(new, ae, mm, nmap)
    return new


# ----------------------------------------------------------------------------- planner helpers

# version -> (autoencoder, MinMax, NeuralMap); a few models at most.
_CACHE: "OrderedDict[str, tuple[Autoencoder, MinMax, NeuralMap]]" = OrderedDict()
_CACHE_SIZE = 4
_LOCK = threading.Lock()


def _remember(model: Model, ae: Autoencoder, mm: MinMax, nmap: NeuralMap) -> None:
    with _LOCK:
        _CACHE[model.version] = (ae, mm, nmap)
        _CACHE.move_to_end(model.version)
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)


def _cached(model: Model) -> tuple[Autoencoder, MinMax, NeuralMap]:
    with _LOCK:
        hit = _CACHE.get(model.version)
        if hit is not None and hit[2].n == model.n_neurons:
            _CACHE.move_to_end(model.version)
            return hit
    ae = ae_from_numpy(model.ae_arch, model.ae_state)
    entry = (ae, MinMax(np.asarray(model.norm_lo, np.float64), np.asarray(model.norm_hi, np.float64)),
             NeuralMap(model.W))
    _remember(model, *entry)
    return entry


def neural_map(model: Model) -> NeuralMap:
    """The model's NeuralMap (k-d trees built lazily, cached per model version)."""
    return _cached(model)[2]


def encode_states(model: Model, A: np.ndarray) -> np.ndarray:
    """Physical motor-sensory states A (n, 23) (or (23,)) -> augmented unit inputs X (n, d + 1)."""
    return Encoder(model, _cached(model)[0]).encode(A)


def decode_neurons(model: Model, idx: np.ndarray) -> np.ndarray:
    """Neuron indices (n,) -> decoded states (n, 23) float64 in physical units of A."""
    return Encoder(model, _cached(model)[0]).decode(idx)
