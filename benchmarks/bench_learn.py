"""Benchmark of the learner's three passes (not collected by pytest).

    python benchmarks/bench_learn.py                    # synthetic babbling: 700 (1 start), 2400 (8 starts)
    python benchmarks/bench_learn.py data.npz [...]     # a saved Dataset (Dataset.arrays() in an .npz)
    python benchmarks/bench_learn.py --episodes 2400 --starts 8 --latent 6 --set bundle.phi=3
    python benchmarks/bench_learn.py --babble --episodes 700 2400   # real babbling, in process (MuJoCo)

Prints seconds per pass (normalise + AE, encode + map, firing, bundles, decode), the map sizes,
Table I figures and peak memory: ru_maxrss of this process (before and after learn()), and with
``--tracemalloc`` a second learn() under tracemalloc for the peak of Python / numpy allocations
(tracemalloc slows the torch loop ~2x, so the timings come from the first, untraced run).

The synthetic babbling imitates the real one (shared/body/kinematics.py when present): joint goals on a
smooth one-parameter "arc" family, minimum-jerk joint trajectories from the start with a random
mid-course via-point offset (sigma 0.25 rad), 2-3 s at 20 Hz (41-61 samples), measured joints as
a first-order lag of the command, the hand seen from the head.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import tracemalloc

import numpy as np

from reach.shared.body import arm, features
from reach.shared import config
from reach.shared.learning.dataset import Dataset
from results import table, write_section


def _fk_head(q: np.ndarray) -> np.ndarray:
    try:
        from reach.shared.body import kinematics
        chest = kinematics.fk_hand(q)
    except Exception:  # a stand-in planar-ish chain if kinematics is not there
        l1, l2 = 0.28, 0.40
        a, b, c = q[..., 0], q[..., 1], q[..., 3]
        chest = np.stack([l1 * np.sin(a) + l2 * np.sin(a + c), 0.18 + 0.3 * np.sin(b) + 0.05 * q[..., 2],
                          0.23 - l1 * np.cos(a) - l2 * np.cos(a + c)], -1)
    return arm.chest_to_head(chest)


def _q_arc(theta: np.ndarray) -> np.ndarray:
    """A smooth joint-space family standing in for IK on the arc, theta in [0, 1] -> (…, 5) rad."""
    theta = np.asarray(theta, float)[..., None]
    qa = np.array([0.9, -0.9, 0.1, 0.6, 0.3])
    qb = np.array([1.3, 0.1, -0.3, 0.2, 0.6])
    bend = np.array([0.25, 0.1, 0.2, 0.35, 0.0])
    return qa + theta * (qb - qa) + np.sin(np.pi * theta) * bend


def synthetic_dataset(n_episodes: int, n_starts: int = 1, seed: int = 0, dt: float = 0.05,
                      via_sigma: float = 0.25) -> Dataset:
    rng = np.random.default_rng(seed)
    starts_theta = np.array([1.0]) if n_starts == 1 else np.linspace(0.0, 1.0, n_starts)
    samples, hands, lens, sid, goals, qg = [], [], [], [], [], []
    for k in range(n_episodes):
        s_id = k % n_starts
        q0 = _q_arc(starts_theta[s_id])
        th = rng.uniform(0, 1)
        q1 = _q_arc(th)
        T = rng.uniform(2.0, 3.0)
        n = int(round(T / dt)) + 1
        s = np.linspace(0.0, 1.0, n)[:, None]
        mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
        bump = 16 * s ** 2 * (1 - s) ** 2
        via = rng.normal(0.0, via_sigma, 5)
        cmd_q = q0 + (q1 - q0) * mj + via * bump
        cmd_qd = np.gradient(cmd_q, dt, axis=0)
        # measured joints: first-order lag (time constant 0.04 s) of the command, small noise
        a = np.exp(-dt / 0.04)
        q = np.empty_like(cmd_q)
        q[0] = cmd_q[0]
        for i in range(1, n):
            q[i] = a * q[i - 1] + (1 - a) * cmd_q[i]
        q += rng.normal(0, 2e-4, q.shape)
        qd = np.gradient(q, dt, axis=0)
        head = _fk_head(q)
        samples.append(features.assemble(cmd_q, cmd_qd, q, qd, head))
        hands.append(arm.head_to_chest(head))
        lens.append(n)
        sid.append(s_id)
        goals.append(hands[-1][-1])
        qg.append(q1)
    E = n_episodes
    return Dataset(np.concatenate(samples), np.concatenate(hands),
                   np.concatenate([[0], np.cumsum(lens)]).astype(np.int64), np.array(sid, np.int32),
                   np.array(goals), np.array(qg), np.arange(E, dtype=np.int64) + seed * 100000,
                   np.arange(E, dtype=np.int64), dt)


def babbled_dataset(n_episodes: int, n_starts: int, seed: int = 1) -> Dataset:
    """Real babbling (oracle + MuJoCo sim) in this process, into a temporary run folder."""
    import tempfile
    from pathlib import Path

    from reach.services.babbler.run import RunParams, run_local
    from reach.services.common.store import DatasetStore
    with tempfile.TemporaryDirectory(prefix="bench-learn-") as home:
        s = run_local(config.load(), Path(home), RunParams("train", n_episodes, n_starts, seed))
        return DatasetStore(Path(home), s.dataset).load()


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bench(ds: Dataset, cfg: config.Config, label: str, trace: bool = False) -> list[str]:
    """Learn once (and once more under tracemalloc when ``trace``); print the figures and return
    the row of the results table."""
    from reach.shared.learning.learn import learn
    rss0 = _rss_mib()
    t = time.perf_counter()
    model = learn(ds, cfg)
    wall = time.perf_counter() - t
    rss1 = _rss_mib()
    m = model.metrics
    peak = None
    if trace:
        del model
        tracemalloc.start()
        learn(ds, cfg)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    print(f"\n== {label}: {ds.n_episodes} episodes, {len(ds.samples)} rows, |A'| = {cfg.ae.latent_dim}, "
          f"phi = {cfg.bundle.phi}, {cfg.bundle.variant}, res x{cfg.map.resolution_factor}")
    for k in sorted(m):
        if k.startswith("seconds_"):
            print(f"  {k:28s} {m[k]:8.2f} s")
    print(f"  {'total (wall)':28s} {wall:8.2f} s")
    print(f"  AE: test RMSE {m['test_rmse']:.4f}, EV {m['test_explained_variance']:.4f}, "
          f"epochs {m['ae']['epochs']}/{m['ae']['epochs_planned']}, updates {m['ae']['updates']}")
    print(f"  map: {m['n_neurons']} neurons ({m['n_cells_occupied']} occupied cells), "
          f"{m['n_connected']} connected ({m['n_connected'] / max(m['n_neurons'], 1):.1%}), "
          f"{m['n_synapses']} synapses, {m['n_events']} co-activations, max hits {m['max_hits']}")
    print(f"  res = {np.round(m['res'], 5).tolist()}")
    traced = f", tracemalloc peak {peak / 2**20:.0f} MiB" if peak is not None else ""
    print(f"  peak memory: ru_maxrss {rss0:.0f} MiB before learn, {rss1:.0f} MiB after{traced}")
    order = ["autoencoder", "map", "firing", "bundles", "decode"]  # the passes in the order they run
    keys = [k for k in m if k.startswith("seconds_") and k != "seconds_total"]
    keys.sort(key=lambda k: (order.index(k[8:]) if k[8:] in order else len(order), k))
    passes = ", ".join(f"{k[8:]} {m[k]:.1f}" for k in keys)
    return [label, f"{ds.n_episodes} x {len(np.unique(ds.start_id))} starts", f"{cfg.ae.latent_dim}", f"{wall:.1f}",
            passes, f"{m['n_neurons']:,} / {m['n_connected']:,} / {m['n_synapses']:,}",
            f"{m['test_rmse']:.4f} / {m['test_explained_variance']:.3f}", f"{rss1:.0f}"]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("datasets", nargs="*", help=".npz files holding Dataset.arrays()")
    p.add_argument("--episodes", type=int, nargs="*", help="synthetic sizes (default 700 and 2400)")
    p.add_argument("--starts", type=int, default=None, help="1 or 8 (default: 1 for 700, 8 otherwise)")
    p.add_argument("--latent", type=int, default=None, help="|A'| (default 5 for one start, 6 for eight)")
    p.add_argument("--set", action="append", default=[], help="config override section.key=value")
    p.add_argument("--babble", action="store_true",
                   help="babble the data in process with the real babbler and sim (services.babbler.run)")
    p.add_argument("--tracemalloc", action="store_true", help="a second, traced learn for the numpy peak")
    a = p.parse_args(argv)
    runs: list[tuple[str, Dataset, int]] = []
    for path in a.datasets:
        with np.load(path) as f:
            ds = Dataset.from_arrays(dict(f))
        starts = len(np.unique(ds.start_id))
        runs.append((path, ds, starts))
    if not a.datasets:
        for e in a.episodes or [700, 2400]:
            starts = a.starts or (1 if e <= 700 else 8)
            t = time.perf_counter()
            ds = babbled_dataset(e, starts, seed=1) if a.babble else synthetic_dataset(e, starts, seed=1)
            kind = "babbled" if a.babble else "synthetic"
            print(f"{kind} {e} episodes x {starts} starts: {len(ds.samples)} rows in "
                  f"{time.perf_counter() - t:.1f} s")
            runs.append((f"{kind}-{e}", ds, starts))
    rows = []
    for label, ds, starts in runs:
        latent = a.latent or (5 if starts == 1 else 6)
        cfg = config.load(overrides=[f"ae.latent_dim={latent}", *a.set])
        rows.append(bench(ds, cfg, label, a.tracemalloc))
    write_section("learn", table(["data", "episodes", "|A'|", "learn s (wall)", "passes (s)",
                                  "neurons / connected / synapses", "test RMSE / EV", "peak ru_maxrss (MiB)"], rows))


if __name__ == "__main__":
    sys.exit(main())
