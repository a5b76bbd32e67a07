"""The learned model as plain arrays (pure; files are written by services/common/store.py).

Index convention (stated once, tested in tests/unit/test_learner.py): matrices are stored
post x pre, as eq. 1 writes B_ij = "connection to neuron i from neuron j" with r_i(t) r_j(t+dt):
``B[i, j] > 0`` means neuron j fired right AFTER neuron i during babbling, so eq. 3's ``B @ beta``
carries activity from later neurons back to earlier ones (backward spreading from the goal).
Alg. 1's ``B[j, i]`` and Alg. 2's ``F[r, n]`` name the synapse pre -> post: the successors n of
neuron r (n follows r) are the non-zeros of row r of B, with weight ``F[r -> n] = B[r, n]``, and
``F = B.T`` as a matrix (eq. 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp


def connected_rows(connected: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows (k,) int64, present (k,) bool): the row of each neuron of idx (k,) in the sorted
    ``connected`` (Model.connected) and whether it is there (a neuron with no synapse has no row;
    its row is then any valid one, or 0 when connected is empty)."""
    connected, idx = np.asarray(connected, np.int64), np.asarray(idx, np.int64)
    if len(connected) == 0:
        return np.zeros(idx.shape, np.int64), np.zeros(idx.shape, bool)
    rows = np.minimum(np.searchsorted(connected, idx), len(connected) - 1)
    return rows, connected[rows] == idx


@dataclass
class Model:
    version: str  # e.g. "m-20261213-091500-ab12cd"
    config: dict[str, Any]  # shared.config.to_dict of the config it was learned with
    dataset_checksum: str
    # Pass 1: min-max normalisation of A and the autoencoder.
    norm_lo: np.ndarray  # (23,)
    norm_hi: np.ndarray  # (23,)
    ae_arch: dict[str, Any]  # {"dim": 23, "latent_dim": d, "hidden": [64, 32]}
    ae_state: dict[str, np.ndarray]  # torch state_dict as numpy arrays
    # Pass 2: the neural map (the same neurons for B, F and C).
    W: np.ndarray  # (N, d + 1) float32, unit-norm centres, column 0 the pseudo-feature (eq. 4)
    res: np.ndarray  # (d,) per-feature resolution in the unit-ball coordinates (eq. 5)
    scale: float  # latent z (tanh, in [-1, 1]^d) -> unit-ball coordinates u = z * scale
    # Pass 3: trajectory bundles.
    B: sp.csr_matrix  # (N, N) float32, post x pre (see module docstring)
    clock: float  # babbling time (s) up to which eq. 1 has been integrated (online updates)
    # Derived, for planning: the neurons that carry any synapse, decoded once at learn time.
    connected: np.ndarray  # (Nc,) int64, sorted indices of neurons with any synapse
    decoded: np.ndarray  # (Nc, 23) float32, decoder(W[connected]) in physical units of A
    hand: np.ndarray  # (Nc, 3) float32, decoded vision features mapped to the chest frame (m)
    metrics: dict[str, Any] = field(default_factory=dict)  # Table I, counts, timings
    # (Nc,) float32 m, each connected neuron's body error (shared/learning/body_error.py); None: a
    # model learned before it was kept
    body_error: np.ndarray | None = None
    # ae.body_model = "forward" (shared/learning/forward_model.py): the forward model's weights and input
    # range, and its body at each connected neuron's decoded joints, (Nc, P, 3) float32 m, chest frame
    # (P = 3: elbow, wrist, hand; 1 in the paper's layout); None otherwise
    forward_state: dict[str, np.ndarray] | None = None
    forward_body: np.ndarray | None = None

    @property
    def n_neurons(self) -> int:
        return int(self.W.shape[0])

    @property
    def n_synapses(self) -> int:
        return int(self.B.nnz)

    @property
    def latent_dim(self) -> int:
        return int(self.W.shape[1] - 1)
