"""Test sets whose starts lie off the babbled ones (shared/babbling/start_sets.py): jittered
held-out starts and pushed babbled starts, babbled for real and recomputed alike by the
evaluator (shared/evaluation/test_sets.episode_starts)."""

from __future__ import annotations

import numpy as np

from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared import config
from reach.shared.babbling import babble, start_sets
from reach.shared.body import arm, features
from reach.shared.evaluation import test_sets

CFG = config.load()


def specs(kind: str, ids: list[int], seed: int = 11) -> list[babble.EpisodeSpec]:
    base = babble.general_starts(CFG, 8) if start_sets.base_kind(kind) == "heldout" else babble.start_poses(CFG, 8)
    return babble.episode_specs(CFG, seed, ids, base, kind)


def test_jittered_starts_move_every_joint_within_the_jitter_and_keep_the_goals():
    ids = list(range(40))
    held, jit = specs("heldout", ids), specs("jittered", ids)
    d = np.array([j.q_start - h.q_start for h, j in zip(held, jit)])
    assert np.abs(d).max() <= CFG.eval.start_jitter_rad + 1e-12
    assert (np.abs(d) > 1e-4).all(axis=1).mean() > 0.9  # every joint moves (unless clipped at a limit)
    same = np.mean([np.allclose(h.goal, j.goal) for h, j in zip(held, jit)])
    assert same > 0.9  # goals come from their own generator (an IK redraw may differ)


def test_pushed_starts_move_only_the_shoulder_within_the_push():
    ids = list(range(40))
    test, push = specs("test", ids), specs("pushed", ids)
    d = np.array([p.q_start - t.q_start for t, p in zip(test, push)])
    assert np.abs(d[:, 3:]).max() == 0.0
    assert np.abs(d[:, :3]).max() <= CFG.eval.push_rad + 1e-12 and np.abs(d[:, :3]).max() > 0.2
    lo, hi = arm.LIMITS[:5, 0], arm.LIMITS[:5, 1]
    q = np.array([p.q_start for p in push])
    assert (q >= lo).all() and (q <= hi).all()


def test_the_same_start_in_any_order_of_ids():
    a = {s.episode_id: s.q_start for s in specs("jittered", [3, 9, 1])}
    b = {s.episode_id: s.q_start for s in specs("jittered", [1, 3, 9])}
    for i in a:
        np.testing.assert_array_equal(a[i], b[i])


def test_the_evaluator_starts_where_the_babbler_started(tmp_path):
    for kind, ts in (("jittered", test_sets.JITTERED_STARTS), ("pushed", test_sets.PUSHED_STARTS)):
        p = RunParams(kind, 5, 8, 21)
        run_local(CFG, tmp_path, p)
        ds = DatasetStore(tmp_path, p.name()).load()
        q = test_sets.episode_starts(CFG, ts, 8, ds)
        first = np.array([ds.episode(k)[0, features.Q] for k in range(ds.n_episodes)])
        np.testing.assert_allclose(first, q, atol=5e-3)  # the sim starts there (its first sample)
        base = test_sets.start_poses(CFG, ts, 8)[ds.start_id]
        assert np.abs(q - base).max() > 1e-3


def test_E9_runs_the_three_start_sets_by_its_name_only():
    from reach.services.evaluator import runner
    quick, full = runner.resolve(["e9"], True)["E9"], runner.resolve(["E9"], False)["E9"]
    assert quick.variable == full.variable == "test_set"
    assert full.conditions == ["held-out starts", "jittered starts", "pushed starts"]
    assert [ts.kind for ts in test_sets.for_variable("test_set", full.conditions)] == ["heldout", "jittered", "pushed"]
    assert full.starts == 8 and full.test == 1200 and quick.test < full.test
    assert "E9" not in runner.resolve(["all"], False) and "E6" in runner.resolve(["all"], False)
