"""The smoothing around obstacles no wider than the map finds clear (shared/planning/clear_smoothing.py)
and the whole-path check it uses (entry.path_is_clear)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from reach.shared.planning import entry
from reach.shared.planning.clear_smoothing import clear_smoothed
from reach.shared.planning.time_law import smooth_path

LO, HI = np.full(5, -2.0), np.full(5, 2.0)


@pytest.mark.parametrize("seed", range(20))
def test_the_whole_path_check_asks_for_every_step_s_postures(seed: int) -> None:
    """The postures path_is_clear looks up are those of every step's move_is_clear, in order, and
    so is its answer."""
    rng = np.random.default_rng(seed)
    tree = cKDTree(rng.uniform(-1, 1, (200, 5)))  # 200 remembered postures
    asked: list[np.ndarray] = []

    def posture(q: np.ndarray) -> np.ndarray:
        asked.append(np.array(q))
        return tree.query(q)[1].astype(np.int64)

    blocked = rng.random(200) < rng.uniform(0.0, 0.2)
    q = np.cumsum(rng.normal(0, rng.uniform(0.005, 0.1), (int(rng.integers(2, 30)), 5)), axis=0)
    want = all([entry.move_is_clear(a, b, posture, blocked) for a, b in zip(q[:-1], q[1:])])  # every step asked
    per_step = np.vstack(asked)
    asked.clear()
    assert entry.path_is_clear(q, posture, blocked) == want
    assert len(asked) == 1 and np.array_equal(asked[0], per_step)  # one query, the same postures


def test_the_whole_path_check_passes_a_path_of_one_point_and_sees_a_short_step() -> None:
    blocked = np.array([False, True])
    beyond = lambda q: (q[:, 0] > 0.5).astype(np.int64)  # noqa: E731 - neuron 1 remembers the postures past 0.5 rad
    assert entry.path_is_clear(np.full((1, 5), 0.9), beyond, blocked)  # no step: nothing to check
    path = np.array([np.zeros(5), np.full(5, 0.3), np.full(5, 0.3) + [0.21, 0, 0, 0, 0]])
    assert not entry.path_is_clear(path, beyond, blocked)  # the last step's end
    assert entry.path_is_clear(path[:2], beyond, blocked)
    middle = lambda q: (np.abs(q[:, 0] - 0.5) < 0.011).astype(np.int64)  # noqa: E731 - only postures near 0.5 rad
    across = np.array([np.zeros(5), np.full(5, 1.0)])  # both ends clear, the middle of the step not
    assert entry.path_is_clear(across[:1], middle, blocked) and not entry.path_is_clear(across, middle, blocked)
    assert entry.path_is_clear(np.array([np.full(5, 0.5), np.full(5, 0.6)]), middle, blocked)  # the start is not checked


def _zigzag() -> np.ndarray:
    t = np.linspace(0, 1, 30)[:, None]
    return np.hstack([t, 0.2 * np.sign(np.sin(12 * t)), t, t, t])  # corners that smoothing cuts


def test_a_path_the_map_finds_clear_keeps_its_whole_smoothing() -> None:
    q = _zigzag()
    out, sigma = clear_smoothed(q, 2.0, LO, HI, lambda p: True)
    assert sigma == 2.0 and np.array_equal(out, np.clip(smooth_path(q, 2.0), LO, HI))


def test_a_flagged_path_is_smoothed_less_then_not_at_all() -> None:
    q = _zigzag()
    seen: list[float] = []

    def narrow_enough(p: np.ndarray) -> bool:  # accepts only what keeps within 0.13 of the corners
        seen.append(float(np.abs(p[:, 1]).max()))
        return bool(np.abs(p - q).max() < 0.13)

    out, sigma = clear_smoothed(q, 2.0, LO, HI, narrow_enough)
    assert 0 < sigma < 2.0 and len(seen) >= 2
    assert np.array_equal(out, np.clip(smooth_path(q, sigma), LO, HI))
    out, sigma = clear_smoothed(q, 2.0, LO, HI, lambda p: False)
    assert sigma == 0.0 and np.array_equal(out, q)  # nothing passes: the path through the neurons
    out, sigma = clear_smoothed(q[:2], 2.0, LO, HI, lambda p: pytest.fail("nothing to smooth, nothing to check"))
    assert sigma == 0.0 and np.array_equal(out, q[:2])
    wide = q.copy()
    wide[0, 0] = 5.0
    assert clear_smoothed(wide, 2.0, LO, HI, lambda p: False)[0][0, 0] == 2.0  # clipped to the limits
