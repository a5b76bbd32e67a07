"""The learner's three passes on small hand-built trajectories (shared/learning/autoencoder.py,
shared/learning/neural_map.py, shared/learning/bundles.py, shared/learning/learn.py)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse as sp
import torch

from reach.shared.learning import autoencoder as ae_mod
from reach.shared import config
from reach.shared.body import features
from reach.shared.learning.autoencoder import MinMax, ae_from_numpy, decode, encode, fit_minmax, state_to_numpy
from reach.shared.learning.bundles import (Events, F_of, accumulate, bundle_events, calculate_weight, connected_neurons, sample_times)
from reach.shared.learning.dataset import Dataset
from reach.shared.learning.learn import decode_neurons, encode_states, learn, neural_map, online_update
from reach.shared.learning.neural_map import (NeuralMap, augment, build_centres, default_scale, med_res, to_unit, unique_rows)

torch.set_num_threads(1)


# ----------------------------------------------------------------------------- helpers


def synthetic_dataset(n_episodes: int, seed: int = 0, T: int = 30, dt: float = 0.05) -> Dataset:
    """23 features generated from 3 smooth latent curves per episode (a fixed smooth mixing)."""
    rng = np.random.default_rng(seed)
    mix = np.random.default_rng(123)
    A1, b1 = mix.normal(0, 1.0, (3, 23)), mix.normal(0, 0.3, 23)
    s = np.linspace(0.0, 1.0, T)[:, None]
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    rows = []
    for _ in range(n_episodes):
        a, b = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        z = a + (b - a) * mj + rng.normal(0, 0.3, 3) * 16 * s ** 2 * (1 - s) ** 2  # (T, 3)
        rows.append(np.tanh(z @ A1 + b1) * features.HI * 0.5)
    E = n_episodes
    samples = np.concatenate(rows)
    return Dataset(samples, samples[:, features.VISION].copy(), np.arange(E + 1, dtype=np.int64) * T,
                   np.zeros(E, np.int32), np.zeros((E, 3)), np.zeros((E, 5)), np.arange(E, dtype=np.int64),
                   np.arange(E, dtype=np.int64), dt)


def grid_map(n: int = 9, d: int = 2, step: float = 0.05) -> tuple[NeuralMap, np.ndarray]:
    """A hand-built map: centres on an n^d grid around the origin, spacing ``step``."""
    ax = (np.arange(n) - n // 2) * step
    C = np.stack(np.meshgrid(*([ax] * d), indexing="ij"), -1).reshape(-1, d)
    return NeuralMap.from_centres(C), C


# ----------------------------------------------------------------------------- pass 2: the map


def test_augment_gives_unit_norms():
    rng = np.random.default_rng(0)
    U = rng.uniform(-0.5, 0.5, (200, 5))
    U[:3] *= 5.0  # outside the ball: projected onto the sphere
    X = augment(U)
    assert X.shape == (200, 6)
    np.testing.assert_allclose(np.linalg.norm(X, axis=1), 1.0, atol=1e-12)
    inside = np.linalg.norm(U, axis=1) < 1
    np.testing.assert_allclose(X[inside, 0], np.sqrt(1 - (U[inside] ** 2).sum(1)))
    np.testing.assert_array_equal(X[inside, 1:], U[inside])
    assert (X[:, 0] >= 0).all()
    assert augment(np.zeros(3)).tolist() == [1.0, 0.0, 0.0, 0.0]


def test_default_scale_puts_the_cube_in_the_ball():
    for d in (2, 5, 6, 10):
        s = default_scale(d, 0.95)
        assert np.linalg.norm(to_unit(np.ones(d), s)) == pytest.approx(0.95)


def test_med_res_by_hand_on_two_episodes():
    U = np.array([[0.0, 0.0], [0.1, 0.0], [0.3, 0.05],  # episode 0
                  [1.0, 1.0], [1.0, 1.2], [1.4, 1.2]])  # episode 1 (the jump 0 -> 1 is not a step)
    ep = np.array([0, 0, 0, 1, 1, 1])
    # steps |du|: feature 0: 0.1, 0.2, 0.0, 0.4 -> median 0.15; feature 1: 0, 0.05, 0.2, 0 -> 0.025
    np.testing.assert_allclose(med_res(U, ep), [0.15, 0.025])


def test_med_res_guards_a_still_feature():
    U = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0], [0.4, 0.3]])
    res = med_res(U, np.zeros(5))
    assert res[0] == pytest.approx(0.1) and res[1] == pytest.approx(0.3)  # median 0 -> non-zero steps


def test_build_centres_cells_neighbours_and_dedup():
    res = np.array([0.1, 0.1])
    U = np.array([[0.21, -0.09], [0.19, -0.11]])  # both in cell (2, -1)
    C = build_centres(U, res, neighbours=1)
    expect = {(2, -1), (3, -1), (1, -1), (2, 0), (2, -2)}
    assert {tuple(np.rint(c / res).astype(int)) for c in C} == expect and len(C) == 5
    C2 = build_centres(np.array([[0.0, 0.0], [0.1, 0.0]]), res, neighbours=2)
    assert len(C2) == 14  # 9 + 9 - 4 cells shared on the x axis (x = -1..2, y = 0)
    # a point on the rim: its outer neighbour is pulled just inside the unit ball
    Cr = build_centres(np.array([[0.98, 0.0]]), res, neighbours=1)
    assert (np.linalg.norm(Cr, axis=1) < 1).all()


def test_unique_rows_matches_numpy():
    rng = np.random.default_rng(1)
    cells = rng.integers(-5, 6, (3000, 4))
    np.testing.assert_array_equal(unique_rows(cells), np.unique(cells, axis=0))
    big = np.array([[2 ** 40, 0, -2 ** 40], [0, 0, 0], [2 ** 40, 0, -2 ** 40]])  # no packed key fits
    np.testing.assert_array_equal(unique_rows(big), np.unique(big, axis=0))


def test_firing_equals_brute_force():
    rng = np.random.default_rng(2)
    d, M, phi = 3, 400, 5
    C = rng.uniform(-0.5, 0.5, (M, d))
    nmap = NeuralMap.from_centres(C)
    np.testing.assert_allclose(np.linalg.norm(nmap.W, axis=1), 1.0, atol=1e-6)
    X = augment(rng.uniform(-0.5, 0.5, (300, d)))
    idx, act = nmap.firing(X, phi)
    A = nmap.activity(X)  # (300, M) brute force W @ x
    top = np.argsort(-A, axis=1)[:, :phi]
    np.testing.assert_array_equal(idx, top)
    np.testing.assert_allclose(act, np.take_along_axis(A, top, 1), atol=1e-6)
    assert (np.diff(act, axis=1) <= 0).all()  # rank 0 the most active
    np.testing.assert_allclose(nmap.activity(X[0]), A[0], atol=1e-6)
    # nearest among a subset only
    conn = np.sort(rng.choice(M, 50, replace=False))
    near, a1 = nmap.nearest(X, conn)
    np.testing.assert_array_equal(near, conn[np.argmax(A[:, conn], axis=1)])
    np.testing.assert_array_equal(nmap.nearest(X)[0], top[:, 0])


# ----------------------------------------------------------------------------- pass 3: bundles

LNR3 = np.array([[6, 5, 4], [5, 4, 3], [4, 3, 2]]) / 6.0  # 1 - (p + q) / 6, rows p, columns q
FIX3 = np.ones((3, 3))
PAR3 = np.array([[1, 0, 0], [0, 2 / 3, 0], [0, 0, 1 / 3]])


@pytest.mark.parametrize("variant,expect", [("lnr", LNR3), ("fix", FIX3), ("par", PAR3)])
def test_calculate_weight_by_hand_phi3(variant, expect):
    p, q = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    np.testing.assert_allclose(calculate_weight(p, q, 3, variant), expect)
    assert calculate_weight(0, 0, 1, variant) == 1.0


def test_unknown_variant():
    with pytest.raises(ValueError):
        calculate_weight(0, 0, 3, "xyz")


def _one_synapse(times, w=1.0):
    t = np.asarray(times, float)
    return Events(np.zeros(len(t), np.int64), np.ones(len(t), np.int64), np.full(len(t), w), t)


def test_eq1_decay_closed_form():
    tau, T = 50.0, 30.0
    B = accumulate(_one_synapse([0.0]), 2, eta_D=0.5, tau_D=tau, t_end=T)
    assert B.dtype == np.float32 and sp.isspmatrix_csr(B)
    assert B[0, 1] == pytest.approx(0.5 * np.exp(-T / tau), rel=1e-6)
    # continuing a state B0 at t0 without events: B0 exp(-(t_end - t0) / tau)
    B0 = sp.csr_matrix(np.array([[0, 0.8], [0.3, 0]], np.float32))
    B2 = accumulate(_one_synapse([]), 2, 0.5, tau, t_end=17.0, B0=B0, t0=7.0)
    np.testing.assert_allclose(B2.toarray(), B0.toarray() * np.exp(-10.0 / tau), rtol=1e-6)


def test_eq1_a_synapse_decayed_below_float32_leaves_B():
    """200 tau_D after its event a weight is about 1e-87: a float64 number, 0 in B's float32; it is
    no stored zero (connected_neurons reads the structure), whether integrated now or continued."""
    B = accumulate(_one_synapse([0.0]), 2, eta_D=1.0, tau_D=1.0, t_end=200.0)
    assert B.nnz == 0 and connected_neurons(B).size == 0
    B0 = sp.csr_matrix(np.array([[0, 1.0], [0, 0]], np.float32))
    assert accumulate(_one_synapse([]), 2, 1.0, 1.0, t_end=200.0, B0=B0).nnz == 0
    assert accumulate(_one_synapse([]), 2, 1.0, 1.0, t_end=50.0, B0=B0).nnz == 1  # e^-50 is a float32


def test_eq1_first_fix_event_with_eta_1_is_exactly_one():
    B = accumulate(_one_synapse([3.0]), 2, eta_D=1.0, tau_D=np.inf, t_end=10.0)
    assert B[0, 1] == 1.0
    B = accumulate(_one_synapse([3.0, 4.0, 5.0]), 2, eta_D=1.0, tau_D=np.inf, t_end=10.0)
    assert B[0, 1] == 1.0  # saturation at 1


def test_eq1_repeated_coactivation_closed_form():
    eta, w, tau, delta, K = 0.3, 0.8, 20.0, 0.5, 25
    times = np.arange(K) * delta
    t_end = times[-1] + 2.0
    B = accumulate(_one_synapse(times[::-1].copy(), w), 2, eta, tau, t_end)  # order of events given is free
    a, g = eta * w, np.exp(-delta / tau)
    # B_k = (1 - a) g B_{k-1} + a, B_0 = 0  =>  B_K = B* (1 - ((1 - a) g)^K), B* = a / (1 - (1 - a) g)
    b_star = a / (1 - (1 - a) * g)
    expect = b_star * (1 - ((1 - a) * g) ** K) * np.exp(-2.0 / tau)
    assert B[0, 1] == pytest.approx(expect, rel=1e-6)


def test_two_batches_equal_one_batch():
    rng = np.random.default_rng(3)
    n, E = 30, 4000
    t = np.sort(rng.uniform(0, 100, E))
    ev = Events(rng.integers(0, n, E), rng.integers(0, n, E), rng.uniform(0.1, 1, E), t)
    one = accumulate(ev, n, 0.2, 40.0, t_end=120.0)
    cut = 55.0
    first = t < cut
    part = lambda m: Events(*(a[m] for a in ev))  # noqa: E731
    B1 = accumulate(part(first), n, 0.2, 40.0, t_end=cut)
    two = accumulate(part(~first), n, 0.2, 40.0, t_end=120.0, B0=B1, t0=cut)
    np.testing.assert_allclose(two.toarray(), one.toarray(), rtol=2e-6, atol=1e-7)
    assert two.nnz == one.nnz
    with pytest.raises(ValueError):  # events before the state's clock
        accumulate(part(first), n, 0.2, 40.0, t_end=120.0, B0=B1, t0=cut)


def _two_episodes():
    """Two hand-built episodes through a 9 x 9 grid map: a line and an arc, (N, 3) augmented."""
    nmap, _ = grid_map()
    s = np.linspace(0, 1, 12)
    line = np.stack([-0.15 + 0.3 * s, 0.02 + 0 * s], 1)
    arc = np.stack([0.15 * np.cos(np.pi * s), 0.15 * np.sin(np.pi * s) - 0.05], 1)
    U = np.concatenate([line, arc])
    ep = np.repeat([0, 1], 12)
    return nmap, augment(U), ep


@pytest.mark.parametrize("variant", ["lnr", "fix", "par"])
def test_bundles_only_within_bundles_and_no_self_loops(variant):
    nmap, X, ep = _two_episodes()
    phi = 3
    idx, _ = nmap.firing(X, phi)
    t, clock = sample_times(len(X), 0.05)
    ev = bundle_events(idx, ep, t, phi, variant)
    B = accumulate(ev, nmap.n, 0.5, 1e4, clock)
    allowed = set()
    for k in range(len(X) - 1):  # the test's brute force over points: Alg. 1 literally
        if ep[k] != ep[k + 1]:
            continue
        for p in range(phi):
            for q in range(phi):
                if variant != "par" or p == q:
                    allowed.add((idx[k, p], idx[k + 1, q]))
    Bc = B.tocoo()
    got = set(zip(Bc.row.tolist(), Bc.col.tolist()))
    assert got and got <= allowed
    assert got == {(i, j) for i, j in allowed if i != j}
    assert (B.diagonal() == 0).all()
    assert B.data.max() <= 1.0 and B.data.min() > 0
    F = F_of(B)
    assert sp.isspmatrix_csr(F)
    np.testing.assert_array_equal(F.toarray(), B.toarray().T)


def test_index_convention_earlier_neuron_is_the_row():
    nmap, C = grid_map()
    U = np.array([[0.0, 0.0], [0.05, 0.0], [0.10, 0.0]])  # exactly on three centres, in this order
    idx, _ = nmap.firing(augment(U), 1)
    n0, n1, n2 = idx[:, 0]
    t, clock = sample_times(3, 0.05)
    B = accumulate(bundle_events(idx, np.zeros(3), t, 1, "lnr"), nmap.n, 1.0, np.inf, clock)
    assert B[n0, n1] == 1.0 and B[n1, n2] == 1.0  # B[earlier, later]
    assert B[n1, n0] == 0 and B[n2, n1] == 0 and B.nnz == 2
    F = F_of(B)
    assert F[n1, n0] == 1.0  # F = B^T
    np.testing.assert_array_equal(connected_neurons(B), np.sort([n0, n1, n2]))


def test_bundle_events_weights_and_times():
    idx = np.array([[0, 1, 2], [3, 4, 5], [9, 9, 9]])
    ev = bundle_events(idx, np.array([0, 0, 1]), np.array([0.0, 0.05, 0.1]), 3, "lnr")
    assert len(ev.post) == 9  # no pair across the episode boundary
    W = np.zeros((10, 10))
    W[ev.post, ev.pre] = ev.w
    np.testing.assert_allclose(W[:3, 3:6], LNR3)
    assert (ev.t == 0.05).all()


# ----------------------------------------------------------------------------- pass 1: autoencoder


def test_minmax_round_trip_and_constant_feature():
    X = np.array([[0.0, 5.0, 1.0], [2.0, 5.0, 3.0], [1.0, 5.0, 2.0]])
    mm = fit_minmax(X)
    Xn = mm.apply(X)
    assert np.isfinite(Xn).all() and Xn.min() == 0 and Xn.max() == 1
    np.testing.assert_array_equal(Xn[:, 1], 0.0)
    np.testing.assert_allclose(mm.invert(Xn), X)
    assert isinstance(mm, MinMax)


def test_split_is_by_episode():
    tr, va, te = ae_mod.split_episodes(50, 0.1, 0.1, seed=0)
    assert len(va) == 5 and len(te) == 5 and len(tr) == 40
    assert not (set(tr) & set(va) or set(tr) & set(te) or set(va) & set(te))


def test_autoencoder_learns_three_latent_curves():
    ds = synthetic_dataset(60, seed=0)
    mm = fit_minmax(ds.samples)
    Xn = mm.apply(ds.samples)
    conf = config.AutoencoderConf(latent_dim=3, epochs=80, batch_size=128, lr=1e-2, patience=30)
    ae, rep = ae_mod.train_autoencoder(Xn, ds.episode_index(), conf)
    assert rep["test_rmse"] < 0.05, rep
    assert rep["test_explained_variance"] > 0.9, rep
    assert rep["seconds"] < 20
    assert rep["e_test"] == 6 and rep["n_test"] == 6 * 30
    Z = encode(ae, Xn)
    assert Z.shape == (len(Xn), 3) and np.abs(Z).max() <= 1.0
    ae2 = ae_from_numpy(ae.arch, state_to_numpy(ae))
    np.testing.assert_array_equal(decode(ae2, Z), decode(ae, Z))


def test_table1_metrics_definitions():
    X = np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 5.0]])
    Xh = X + np.array([[0.1, 0.0], [-0.1, 0.0], [0.0, 0.3]])
    m = ae_mod.reconstruction_metrics(X, Xh)
    assert m["rmse"] == pytest.approx(np.sqrt((0.01 + 0.01 + 0.09) / 6))
    E = X - Xh
    assert m["explained_variance"] == pytest.approx(1 - E.var(0).sum() / X.var(0).sum())


# ----------------------------------------------------------------------------- learn end to end


def _small_cfg(**over):
    sets = ["ae.latent_dim=3", "ae.epochs=40", "ae.batch_size=128", "ae.lr=0.01", "bundle.tau_D=100.0",
            "bundle.eta_D=0.5", "map.resolution_factor=2"]
    return config.load(overrides=sets + [f"{k}={v}" for k, v in over.items()])


def test_learn_end_to_end_consistent_model():
    ds = synthetic_dataset(40, seed=1)
    cfg = _small_cfg()
    stages = []
    m = learn(ds, cfg, lambda s, f: stages.append((s, f)), checksum="abc")
    assert re.fullmatch(r"m-\d{8}-\d{6}-[0-9a-f]{6}", m.version)
    d = 3
    assert m.W.dtype == np.float32 and m.W.shape[1] == d + 1
    np.testing.assert_allclose(np.linalg.norm(m.W, axis=1), 1.0, atol=1e-6)
    assert sp.isspmatrix_csr(m.B) and m.B.dtype == np.float32 and m.B.shape == (m.n_neurons,) * 2
    assert (m.B.diagonal() == 0).all() and m.B.data.max() <= 1.0
    assert (np.diff(m.connected) > 0).all() and m.connected.dtype == np.int64
    np.testing.assert_array_equal(m.connected, connected_neurons(m.B))
    assert m.decoded.shape == (len(m.connected), 23) and m.decoded.dtype == np.float32
    assert m.hand.shape == (len(m.connected), 3) and m.hand.dtype == np.float32
    assert m.res.shape == (d,) and m.clock == pytest.approx(len(ds.samples) * ds.dt)
    for k in ("test_rmse", "test_explained_variance", "n_neurons", "n_connected", "n_synapses", "res",
              "seconds_autoencoder", "seconds_map", "seconds_firing", "seconds_bundles", "seconds_decode"):
        assert k in m.metrics, k
    assert m.metrics["n_neurons"] == m.n_neurons and m.metrics["n_synapses"] == m.B.nnz
    assert ("decode", 1.0) in stages and m.dataset_checksum == "abc"
    # planner helpers: the decoded neurons agree with decode_neurons; encoding a babbled state
    # and taking its nearest connected neuron lands near it
    np.testing.assert_allclose(decode_neurons(m, m.connected[:20]), m.decoded[:20], rtol=1e-5, atol=1e-5)
    X = encode_states(m, ds.samples[:5])
    assert X.shape == (5, d + 1)
    np.testing.assert_allclose(np.linalg.norm(X, axis=1), 1.0)
    near, _ = neural_map(m).nearest(X, m.connected)
    assert np.isin(near, m.connected).all()


def learned_then_updated(seed: int):
    """(30 synthetic episodes, the small config, the model learned from the first 20, that model
    updated online with the last 10)."""
    ds = synthetic_dataset(30, seed=seed)
    cfg = _small_cfg()
    m1 = learn(ds.subset(np.arange(20)), cfg)
    return ds, cfg, m1, online_update(m1, ds.subset(np.arange(20, 30)), cfg)


def test_online_update_equals_learning_all_at_once():
    ds, cfg, m1, m2 = learned_then_updated(2)
    assert m2.version != m1.version and m2.clock == pytest.approx(len(ds.samples) * ds.dt)
    # reference: all 30 episodes fired on m1's neurons and integrated in one batch from t = 0
    phi, b = cfg.bundle.phi, cfg.bundle
    idx, _ = neural_map(m1).firing(encode_states(m1, ds.samples), phi)
    t, clock = sample_times(len(ds.samples), ds.dt)
    ref = accumulate(bundle_events(idx, ds.episode_index(), t, phi, b.variant), m1.n_neurons, b.eta_D,
                     b.tau_D, clock)
    assert m2.B.nnz == ref.nnz
    np.testing.assert_allclose(m2.B.toarray(), ref.toarray(), rtol=1e-5, atol=1e-7)
    np.testing.assert_array_equal(m2.connected, connected_neurons(m2.B))
    assert len(m2.decoded) == len(m2.connected)
