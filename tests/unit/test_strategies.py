"""Babbling strategies (shared/babbling/strategies.py): paper unchanged, chained reaches that start
where the previous plan ended, random starts near the arc; all pure functions of (seed, id)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared import config
from reach.shared.babbling import babble, oracle, strategies, task
from reach.shared.body import arm, features, kinematics
from reach.shared.errors import BadRequest

CFG = config.Config()
L = 5  # chain length of these tests (the default, 20, needs longer runs to show a boundary)

# The paper's episode specs as babble.episode_specs made them before strategies existed (commit
# 35e8c92), (seed, ids, n_starts, kind) per key: every spec's ids, start, goal, q_goal, commands
# and via offsets, in golden_paper_specs.npz. Written by running that commit's code (2026-12-20).
# Compared within 1e-9 rad (m), not bit for bit: the bits follow the numpy and scipy builds (a
# sha256 over them, which this test held before, changed with the machine's environment while
# that commit's own code gave the same specs as today's).
PAPER_KEYS = [(1, (0, 1, 2, 7, 8, 13, 299), 8, "train"), (5, (3, 40, 41), 1, "train"), (1, (0, 1, 9), 8, "test")]
GOLDEN = Path(__file__).with_name("golden_paper_specs.npz")
FIELDS = ("q_start", "goal", "q_goal", "cmd", "via")


def assert_paper(specs: list[babble.EpisodeSpec], key: tuple) -> None:
    """specs equal the golden ones of PAPER_KEYS[key] (ids exactly, arrays within 1e-9)."""
    k = PAPER_KEYS.index(key)
    with np.load(GOLDEN) as z:
        want = sorted({n.split("/")[1] for n in z.files if n.startswith(f"k{k}/")}, key=lambda e: int(e[2:]))
        assert [f"ep{s.episode_id}" for s in specs] == want
        for s in specs:
            p = f"k{k}/ep{s.episode_id}/"
            assert z[p + "meta"].tolist() == [s.episode_id, s.seed, s.start_id]
            for name, a in zip(FIELDS, (s.q_start, s.goal, s.plan.q_goal, s.plan.cmd, s.plan.via)):
                np.testing.assert_allclose(np.asarray(a, np.float64), z[p + name], atol=1e-9, rtol=0, err_msg=p + name)


@pytest.fixture(scope="module")
def starts8() -> np.ndarray:
    return babble.start_poses(CFG, 8)


def same(a: babble.EpisodeSpec, b: babble.EpisodeSpec) -> bool:
    return (a.episode_id == b.episode_id and a.start_id == b.start_id and np.array_equal(a.q_start, b.q_start)
            and np.array_equal(a.goal, b.goal) and np.array_equal(a.plan.cmd, b.plan.cmd))


@pytest.mark.parametrize("key", PAPER_KEYS)
def test_paper_specs_unchanged(key):
    seed, ids, n_starts, kind = key
    qs = babble.start_poses(CFG, n_starts)
    assert_paper(babble.episode_specs(CFG, seed, list(ids), qs, kind), key)
    assert_paper(babble.episode_specs(CFG, seed, list(ids), qs, kind, strategy="paper"), key)


def test_chained_starts_where_the_previous_plan_ended(starts8):
    n = 4 * L + 2  # four whole chains and the start of a fifth
    specs = babble.episode_specs(CFG, 1, list(range(n)), starts8, strategy="chained", chain_length=L)
    for i, s in enumerate(specs):
        assert s.episode_id == i and s.start_id == (i // L) % 8
        np.testing.assert_array_equal(s.plan.q_start, s.q_start)
        if i % L == 0:  # a chain boundary: a babbled start, rotating over the chains
            np.testing.assert_array_equal(s.q_start, starts8[(i // L) % 8])
        else:
            end = strategies.planned_end(specs[i - 1].plan)
            np.testing.assert_allclose(s.q_start, end, atol=1e-9, rtol=0)
            np.testing.assert_allclose(end, specs[i - 1].plan.q_goal, atol=1e-9, rtol=0)
            assert np.linalg.norm(starts8 - s.q_start, axis=1).min() > 1e-6  # really somewhere else
    # goals and via offsets are paper's: only where the reach starts differs
    paper = babble.episode_specs(CFG, 1, list(range(n)), starts8)
    assert all(same(a, b) for a, b in zip(specs[:1], paper[:1]))
    assert all(np.array_equal(a.goal, b.goal) for a, b in zip(specs, paper))


def test_chained_same_specs_in_any_order(starts8):
    full = babble.episode_specs(CFG, 3, list(range(3 * L)), starts8, strategy="chained", chain_length=L)
    ids = [13, 2, 7, 0, 14, 9]  # a resumed or parallel run asks for some ids, in any order
    part = babble.episode_specs(CFG, 3, ids, starts8, strategy="chained", chain_length=L)
    assert [s.episode_id for s in part] == ids
    assert all(same(s, full[s.episode_id]) for s in part)
    for i in ids:  # one at a time, too
        assert same(babble.episode_specs(CFG, 3, [i], starts8, strategy="chained", chain_length=L)[0], full[i])


def test_chains_of_one_are_the_paper(starts8):
    ids = [0, 1, 2, 7, 8, 13, 299]
    chained = babble.episode_specs(CFG, 1, ids, starts8, strategy="chained", chain_length=1)
    assert_paper(chained, (1, tuple(ids), 8, "train"))


def test_random_starts_within_limits_near_the_arc_and_new(starts8):
    ids = list(range(64))
    specs = babble.episode_specs(CFG, 1, ids, starts8, strategy="random-start")
    q = np.array([s.q_start for s in specs])
    assert np.all(q >= arm.LIMITS[:5, 0]) and np.all(q <= arm.LIMITS[:5, 1])
    assert np.all(q >= oracle.LO - 1e-12) and np.all(q <= oracle.HI + 1e-12)
    # not a babbled start: the nearest is centimetres of joint motion away
    assert np.linalg.norm(q[:, None] - starts8[None], axis=-1).min() > 1e-3
    # the hand within START_SPREAD_M radially and in height around the arc's circle
    d = kinematics.fk_hand(q) - np.asarray(CFG.task.arc_centre)
    assert np.all(np.abs(np.hypot(d[:, 0], d[:, 1]) - CFG.task.arc_radius) <= strategies.START_SPREAD_M + 1e-4)
    assert np.all(np.abs(d[:, 2]) <= strategies.START_SPREAD_M + 1e-4)
    assert len({s.start_id for s in specs}) == 8  # seeded from every babbled start
    again = babble.episode_specs(CFG, 1, ids[::-1], starts8, strategy="random-start")[::-1]
    assert all(same(a, b) for a, b in zip(specs, again))
    other = babble.episode_specs(CFG, 2, ids[:4], starts8, strategy="random-start")
    assert not np.allclose(np.array([s.q_start for s in other]), q[:4])
    for s in specs:
        np.testing.assert_allclose(s.plan.cmd[0, :5], s.q_start, atol=1e-12)


def test_strategies_refused_where_they_do_not_apply(starts8):
    with pytest.raises(BadRequest) as e:
        babble.episode_specs(CFG, 1, [0], starts8, kind="test", strategy="chained")
    assert e.value.field == "strategy"
    with pytest.raises(BadRequest) as e:
        babble.episode_specs(CFG, 1, [0], starts8, strategy="zigzag")
    assert e.value.field == "strategy" and "zigzag" in str(e.value)
    with pytest.raises(BadRequest) as e:
        RunParams("train", 10, 8, 1, "chained", 0)
    assert e.value.field == "chain_length"
    with pytest.raises(BadRequest) as e:
        RunParams("heldout", 10, 8, 1, "random-start")
    assert e.value.field == "strategy"


def test_dataset_names_differ_per_strategy():
    assert RunParams("train", 2400, 8, 1).name() == "train-s8-n2400-seed1"  # as before strategies
    assert RunParams("train", 2400, 8, 1, "chained", 20).name() == "train-chained20-s8-n2400-seed1"
    assert RunParams("train", 2400, 8, 1, "random-start").name() == "train-random-start-s8-n2400-seed1"
    assert RunParams("test", 1200, 8, 3001).name() == "test-s8-n1200-seed3001"
    cfg = config.load(overrides=["babble.strategy=chained", "babble.chain_length=7"])
    assert RunParams.of(cfg, "train", 10, 8, 1).name() == "train-chained7-s8-n10-seed1"
    assert RunParams.of(cfg, "test", 10, 8, 1).name() == "test-s8-n10-seed1"  # test sets: the paper's


def test_chained_run_in_process_starts_where_the_last_reach_ended(tmp_path):
    cfg = config.load()
    p = RunParams("train", 2 * 3 + 1, 8, 4, "chained", 3)
    s = run_local(cfg, tmp_path, p)
    assert s.dataset == "train-chained3-s8-n7-seed4"
    store = DatasetStore(tmp_path, s.dataset)
    assert store.params()["strategy"] == "chained" and store.params()["chain_length"] == 3
    ds = store.load(verify=True)
    qs = babble.start_poses(cfg, 8)
    assert ds.episode_id.tolist() == list(range(7)) and ds.start_id.tolist() == [0, 0, 0, 1, 1, 1, 2]
    for k in range(ds.n_episodes):
        first = ds.episode(k)[0, features.Q]  # the first measured joint positions
        if k % 3 == 0:
            np.testing.assert_allclose(first, qs[k // 3], atol=1e-9)
            continue
        # the previous episode's final planned pose (its q_goal) ...
        np.testing.assert_allclose(first, ds.q_goal[k - 1], atol=1e-9)
        # ... which the sim reached within its tracking tolerance (test_robot: 0.02 rad)
        sensed_end = ds.episode(k - 1)[-1, features.Q]
        assert np.abs(sensed_end - ds.q_goal[k - 1]).max() < 0.02
    hand = [ds.episode_hand(k)[[0, -1]] for k in range(ds.n_episodes)]
    assert np.all(task.distance_to_arc(cfg, np.concatenate(hand)) < cfg.task.on_arc_tol_m)


def test_random_start_run_in_process_ends_on_the_arc(tmp_path):
    cfg = config.load()
    s = run_local(cfg, tmp_path, RunParams("train", 4, 8, 4, "random-start"))
    assert s.dataset == "train-random-start-s8-n4-seed4"
    # the ends lie on the arc (max_arc_error_m measures them only: the starts lie off it by design)
    assert s.max_arc_error_m < cfg.task.on_arc_tol_m
    ds = DatasetStore(tmp_path, s.dataset).load()
    specs = babble.episode_specs(cfg, 4, list(range(4)), babble.start_poses(cfg, 8), strategy="random-start")
    for k, spec in enumerate(specs):
        np.testing.assert_allclose(ds.episode(k)[0, features.Q], spec.q_start, atol=1e-9)
    starts = np.array([ds.episode_hand(k)[0] for k in range(ds.n_episodes)])
    assert task.distance_to_arc(cfg, starts).max() > cfg.task.on_arc_tol_m
