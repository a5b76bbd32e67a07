"""Pass 1 (paper IV-A, Table I): min-max normalisation of A and a tanh deep autoencoder A -> A' -> A.

Shapes: ``X`` (N, 23) physical a(t) (shared/body/features.py), ``Xn`` (N, 23) normalised to [0, 1] per
feature over the training data, ``Z`` (N, d) codes in A' with d = |A'| = ``conf.latent_dim``.
The bottleneck is a tanh layer, so every code lies in [-1, 1]^d; the output layer is linear.

Training (``train_autoencoder``): episodes, not rows, are split into train / val / test, so
the test figures measure reconstruction of unseen trajectories (rows of one episode are strongly
correlated). Adam (fused) with a one-cycle learning rate (peak ``conf.lr``, 25 % warm-up, cosine
anneal), mini-batches of ``conf.batch_size``, early stopping on the validation loss with
``conf.patience`` epochs, the best validation weights are kept. Inputs are standardised inside the
net (``Affine``), which is what makes a ~3000-update schedule converge. The number of epochs is
``conf.epochs`` capped by an update budget (``MAX_UPDATES`` optimiser steps, ``epochs_for``): the
one-cycle schedule converges on updates, not epochs, and the cap keeps the learn on 2400 babbled
episodes (~1.3e5 rows) near 9 s on one thread; small data sets get all ``conf.epochs``.
Measured on babbled data (benchmarks/bench_learn.py): peak lr 0.02 gives test RMSE 0.044 (|A'| = 6,
2400 episodes) and 0.048 (|A'| = 5, 700); the config default 3e-3 gives 0.057 and 0.054.

Table I figures, on the test episodes, in normalised units (each feature in [0, 1]):
- ``test_rmse`` = sqrt(mean over rows i and features j of (x_ij - xhat_ij)^2);
- ``test_explained_variance`` = 1 - sum_j Var_i(x_ij - xhat_ij) / sum_j Var_i(x_ij)
  (variance-weighted explained variance; Var is the population variance over test rows).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import torch

from reach.shared.config import AutoencoderConf

# Update budget: a one-cycle schedule converges on the number of optimiser steps rather than on
# epochs; 3000 steps of 512 rows take ~8 s for the 23-64-32-d net on one thread.
MAX_UPDATES = 3000  # the default of AutoencoderConf.max_updates
# Normalised features whose range is below this are treated as constant (no division by ~0).
_MIN_RANGE = 1e-9


# ----------------------------------------------------------------------------- normalisation


@dataclass
class MinMax:
    """Per-feature min-max map x -> (x - lo) / (hi - lo) onto [0, 1] (paper VI, first paragraph).

    ``lo``, ``hi``: (D,) in the physical units of each feature. A constant feature (hi == lo)
    maps to 0 and inverts back to lo (its span is taken as 1).
    """

    lo: np.ndarray
    hi: np.ndarray

    @property
    def span(self) -> np.ndarray:
        s = np.asarray(self.hi, np.float64) - np.asarray(self.lo, np.float64)
        return np.where(s > _MIN_RANGE, s, 1.0)

    def apply(self, X: np.ndarray) -> np.ndarray:
        """Physical (N, D) -> normalised (N, D) float64."""
        return (np.asarray(X, np.float64) - self.lo) / self.span

    def invert(self, Xn: np.ndarray) -> np.ndarray:
        """Normalised (N, D) -> physical (N, D) float64."""
        return np.asarray(Xn, np.float64) * self.span + self.lo


def fit_minmax(X: np.ndarray) -> MinMax:
    """The MinMax of the rows of ``X`` (N, D)."""
    X = np.asarray(X, np.float64)
    return MinMax(X.min(axis=0), X.max(axis=0))


# ----------------------------------------------------------------------------- the network


class Affine(torch.nn.Module):
    """y = (x - shift) / scale (``inverse=False``) or y = x * scale + shift; buffers (dim,)."""

    def __init__(self, dim: int, inverse: bool):
        super().__init__()
        self.inverse = inverse
        self.register_buffer("shift", torch.zeros(dim))
        self.register_buffer("scale", torch.ones(dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.scale + self.shift if self.inverse else (x - self.shift) / self.scale


class Autoencoder(torch.nn.Module):
    """tanh MLP: dim -> hidden... -> latent (tanh) -> reversed hidden... -> dim (linear).

    The normalised input (each feature in [0, 1]) is standardised inside the network (per-feature
    mean and std of the training rows, buffers of the first and last layers) and the output is
    mapped back, so codes and reconstructions stay in the units of ``Xn``; zero-mean inputs make
    the tanh layers converge several times faster.
    """

    def __init__(self, dim: int, latent_dim: int, hidden: tuple[int, ...] | list[int] = (64, 32)):
        super().__init__()
        self.dim, self.latent_dim, self.hidden = int(dim), int(latent_dim), tuple(int(h) for h in hidden)
        enc: list[torch.nn.Module] = [Affine(self.dim, inverse=False)]
        sizes = [self.dim, *self.hidden]
        for a, b in zip(sizes[:-1], sizes[1:]):
            enc += [torch.nn.Linear(a, b), torch.nn.Tanh()]
        enc += [torch.nn.Linear(sizes[-1], self.latent_dim), torch.nn.Tanh()]  # codes in [-1, 1]^d
        dec: list[torch.nn.Module] = []
        sizes = [self.latent_dim, *reversed(self.hidden)]
        for a, b in zip(sizes[:-1], sizes[1:]):
            dec += [torch.nn.Linear(a, b), torch.nn.Tanh()]
        dec += [torch.nn.Linear(sizes[-1], self.dim), Affine(self.dim, inverse=True)]  # linear output
        self.encoder = torch.nn.Sequential(*enc)
        self.decoder = torch.nn.Sequential(*dec)

    @property
    def arch(self) -> dict[str, Any]:
        return {"dim": self.dim, "latent_dim": self.latent_dim, "hidden": list(self.hidden)}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(x))


def state_to_numpy(ae: Autoencoder) -> dict[str, np.ndarray]:
    """The state_dict as float32 numpy arrays (for Model.ae_state)."""
    return {k: v.detach().cpu().numpy().astype(np.float32).copy() for k, v in ae.state_dict().items()}


def ae_from_numpy(arch: dict[str, Any], state: dict[str, np.ndarray]) -> Autoencoder:
    """Rebuild an Autoencoder from Model.ae_arch and Model.ae_state (eval mode)."""
    ae = Autoencoder(arch["dim"], arch["latent_dim"], tuple(arch["hidden"]))
    ae.load_state_dict({k: torch.from_numpy(np.array(v, np.float32)) for k, v in state.items()})
    return ae.eval()


def _batched(fn: Callable[[torch.Tensor], torch.Tensor], X: np.ndarray, out_dim: int,
             batch: int = 65536) -> np.ndarray:
    X = np.asarray(X, np.float32)
    out = np.empty((X.shape[0], out_dim), np.float32)
    with torch.no_grad():
        for s in range(0, X.shape[0], batch):
            out[s:s + batch] = fn(torch.from_numpy(X[s:s + batch])).numpy()
    return out


def encode(ae: Autoencoder, Xn: np.ndarray) -> np.ndarray:
    """Normalised states (N, dim) -> codes Z (N, d) float32 in [-1, 1]^d."""
    return _batched(ae.encoder, Xn, ae.latent_dim)


def decode(ae: Autoencoder, Z: np.ndarray) -> np.ndarray:
    """Codes Z (N, d) -> normalised states (N, dim) float32."""
    return _batched(ae.decoder, Z, ae.dim)


# ----------------------------------------------------------------------------- training


def warm_up() -> None:
    """Pay torch's one-off lazy imports (the first optimiser pulls in torch._dynamo and sympy,
    ~1.5 s) now, e.g. at learner service start, instead of inside the first learn."""
    lin = torch.nn.Linear(2, 2)
    torch.optim.Adam(lin.parameters(), lr=1e-3)


def split_episodes(n_episodes: int, val_fraction: float, test_fraction: float,
                   seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random disjoint episode index sets (train, val, test); val/test get >= 1 episode each
    when their fraction is > 0 and at least 3 episodes exist, train keeps >= 1."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(n_episodes)
    n_test = int(round(n_episodes * test_fraction))
    n_val = int(round(n_episodes * val_fraction))
    if n_episodes >= 3:
        n_test = max(n_test, 1 if test_fraction > 0 else 0)
        n_val = max(n_val, 1 if val_fraction > 0 else 0)
    while n_test + n_val > n_episodes - 1 and (n_test or n_val):
        if n_val >= n_test and n_val:
            n_val -= 1
        else:
            n_test -= 1
    test, val, train = perm[:n_test], perm[n_test:n_test + n_val], perm[n_test + n_val:]
    return np.sort(train), np.sort(val), np.sort(test)


def epochs_for(n_train_rows: int, conf: AutoencoderConf) -> int:
    """conf.epochs, capped so that the run takes at most conf.max_updates optimiser steps."""
    steps_per_epoch = max(1, math.ceil(n_train_rows / conf.batch_size))
    return max(1, min(conf.epochs, conf.max_updates // steps_per_epoch))


def reconstruction_metrics(X: np.ndarray, Xhat: np.ndarray) -> dict[str, float]:
    """Table I figures (module docstring): RMSE and variance-weighted explained variance."""
    X = np.asarray(X, np.float64)
    E = X - np.asarray(Xhat, np.float64)
    rmse = float(np.sqrt(np.mean(E ** 2))) if E.size else float("nan")
    var_x = float(X.var(axis=0).sum()) if len(X) else 0.0
    ev = 1.0 - float(E.var(axis=0).sum()) / var_x if var_x > 0 else float("nan")
    return {"rmse": rmse, "explained_variance": ev}


def train_autoencoder(Xn: np.ndarray, episode_of_row: np.ndarray, conf: AutoencoderConf,
                      progress: Callable[[int, float], None] | None = None
                      ) -> tuple[Autoencoder, dict[str, Any]]:
    """Train on normalised rows ``Xn`` (N, dim); ``episode_of_row`` (N,) episode of each row.

    ``progress(epoch, val_loss)`` is called after every epoch. Returns the autoencoder with the
    best validation weights (eval mode) and a report: test_rmse, test_explained_variance (module
    docstring), val_rmse, train_rmse, epochs (run), epochs_planned, best_epoch, updates, seconds,
    n_train / n_val / n_test (rows), e_train / e_val / e_test (episodes), batch_size, lr.
    Without test episodes the test figures are measured on the validation (or training) rows.
    """
    t_start = time.perf_counter()
    torch.set_num_threads(max(1, conf.threads))
    torch.manual_seed(conf.seed)
    Xn = np.asarray(Xn, np.float32)
    episode_of_row = np.asarray(episode_of_row)
    episodes, ep_idx = np.unique(episode_of_row, return_inverse=True)
    tr_e, va_e, te_e = split_episodes(len(episodes), conf.val_fraction, conf.test_fraction, conf.seed)
    rows = [np.flatnonzero(np.isin(ep_idx, e)) for e in (tr_e, va_e, te_e)]
    tr, va, te = rows
    Xtr = torch.from_numpy(Xn[tr])
    Xva = torch.from_numpy(Xn[va]) if len(va) else Xtr
    dim = Xn.shape[1]

    ae = Autoencoder(dim, conf.latent_dim, conf.hidden)
    with torch.no_grad():  # standardise inside the net (see Autoencoder)
        mu, sd = Xtr.mean(0), Xtr.std(0).clamp_min(1e-3)
        for layer in (ae.encoder[0], ae.decoder[-1]):
            layer.shift.copy_(mu)
            layer.scale.copy_(sd)
    n_epochs = epochs_for(len(tr), conf)
    bs = max(1, min(conf.batch_size, len(tr)))
    steps_per_epoch = math.ceil(len(tr) / bs)
    try:  # the fused CPU kernel saves ~0.6 ms an update at these sizes
        opt = torch.optim.Adam(ae.parameters(), lr=conf.lr, fused=True)
    except (RuntimeError, TypeError):
        opt = torch.optim.Adam(ae.parameters(), lr=conf.lr)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=conf.lr, total_steps=n_epochs * steps_per_epoch,
                                                pct_start=0.25, anneal_strategy="cos",
                                                div_factor=10.0, final_div_factor=1e3)
    gen = torch.Generator().manual_seed(conf.seed)
    best = (math.inf, -1, {k: v.clone() for k, v in ae.state_dict().items()})
    updates, epoch = 0, 0
    for epoch in range(1, n_epochs + 1):
        ae.train()
        perm = torch.randperm(len(tr), generator=gen)
        for s in range(0, len(tr), bs):
            xb = Xtr[perm[s:s + bs]]
            loss = torch.nn.functional.mse_loss(ae(xb), xb)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            updates += 1
        ae.eval()
        with torch.no_grad():
            val = float(torch.nn.functional.mse_loss(ae(Xva), Xva))
        if progress is not None:
            progress(epoch, val)
        if val < best[0]:
            best = (val, epoch, {k: v.clone() for k, v in ae.state_dict().items()})
        elif epoch - best[1] >= conf.patience:
            break
    ae.load_state_dict(best[2])
    ae.eval()

    def recon(idx: np.ndarray) -> dict[str, float]:
        X = Xn[idx]
        return reconstruction_metrics(X, decode(ae, encode(ae, X)))

    test_rows = te if len(te) else (va if len(va) else tr)
    m_test = recon(test_rows)
    report: dict[str, Any] = {
        "test_rmse": m_test["rmse"],
        "test_explained_variance": m_test["explained_variance"],
        "val_rmse": math.sqrt(best[0]),
        "train_rmse": recon(tr)["rmse"],
        "epochs": epoch,
        "epochs_planned": n_epochs,
        "best_epoch": best[1],
        "updates": updates,
        "seconds": time.perf_counter() - t_start,
        "n_train": int(len(tr)), "n_val": int(len(va)), "n_test": int(len(te)),
        "e_train": int(len(tr_e)), "e_val": int(len(va_e)), "e_test": int(len(te_e)),
        "batch_size": bs, "lr": conf.lr,
    }
    return ae, report
