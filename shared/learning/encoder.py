"""A model's way into and out of its map: the autoencoder's encoder and decoder with the model's
min-max normalisation and unit-ball scale, as an object its owner keeps (the planner builds one
per model; no process-wide cache)."""

from __future__ import annotations

import threading

import numpy as np

from reach.shared.learning.autoencoder import Autoencoder, MinMax, ae_from_numpy, decode, encode
from reach.shared.learning.model import Model
from reach.shared.learning.neural_map import augment, to_unit


class Encoder:
    """Encode motor-sensory states into the map and decode neurons out of it, for one model.

    The torch autoencoder is rebuilt from model.ae_arch / ae_state at the first call (a planner
    that never encodes never pays for it) and kept; safe to share between threads.
    """

    def __init__(self, model: Model, autoencoder: Autoencoder | None = None) -> None:
        """``autoencoder``: the model's autoencoder when the caller already has it (learn's cache)."""
        self.model = model
        self.minmax = MinMax(np.asarray(model.norm_lo, np.float64), np.asarray(model.norm_hi, np.float64))
        self._ae: Autoencoder | None = autoencoder
        self._lock = threading.Lock()

    @property
    def autoencoder(self) -> Autoencoder:
        """The model's autoencoder (eval mode), built once."""
        with self._lock:
            if self._ae is None:
                self._ae = ae_from_numpy(self.model.ae_arch, self.model.ae_state)
            return self._ae

    def encode(self, A: np.ndarray) -> np.ndarray:
        """Physical motor-sensory states A (n, 23) (or (23,)) -> augmented unit inputs X (n, d + 1)
        (or (d + 1,)), the map's coordinates (eq. 4)."""
        A = np.asarray(A, np.float64)
        one = A.ndim == 1
        X = augment(to_unit(encode(self.autoencoder, self.minmax.apply(np.atleast_2d(A))), self.model.scale))
        return X[0] if one else X

    def decode(self, idx: np.ndarray) -> np.ndarray:
        """Neuron indices (n,) -> decoded states (n, 23) float64 in physical units of A."""
        idx = np.asarray(idx, np.int64)
        Z = self.model.W[idx, 1:].astype(np.float64) / self.model.scale
        return self.minmax.invert(decode(self.autoencoder, Z.reshape(len(idx), -1)))
