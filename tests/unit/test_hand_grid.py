"""HandGrid's ball query gives the k-d tree's rows, neuron for neuron (shared/planning/hand_grid.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from reach.shared.planning.hand_grid import HandGrid


@pytest.mark.parametrize("seed", range(4))
def test_the_ball_is_the_k_d_trees(seed):
    rng = np.random.default_rng(seed)
    # clustered like a map's hands, float32 as the model stores them, some points on cell edges
    pts = (rng.normal(0.0, 0.08, size=(20000, 3)) + rng.choice([-0.1, 0.0, 0.15], size=(20000, 1))).astype(np.float32)
    pts[:50] = np.round(pts[:50], 2)
    tree = cKDTree(pts.astype(np.float64))
    grid = HandGrid.of(pts, tree)
    targets = np.r_[pts[rng.integers(0, len(pts), 60)].astype(np.float64) + rng.normal(0, 0.005, (60, 3)),
                    pts[:20].astype(np.float64),  # a target on a point and on cell edges
                    [[5.0, 5.0, 5.0], [-0.5, 0.0, 0.0]]]  # outside the grid, and at its edge
    for x in targets:
        for r in (0.001, 0.005, 0.03, 0.2):
            want = np.sort(np.asarray(tree.query_ball_point(x, r), np.int64))
            got = grid.query_ball_point(x, r)
            assert got.dtype == np.int64
            np.testing.assert_array_equal(got, want)
    # at the boundary, to the last bit of r, in or out as in the k-d tree
    x = pts[0].astype(np.float64)
    r0 = float(np.linalg.norm(pts[1].astype(np.float64) - x))
    seen = set()
    for r in (np.nextafter(r0, 0.0), r0, np.nextafter(r0, 1.0)):
        inside = 1 in grid.query_ball_point(x, r).tolist()
        assert inside == (1 in tree.query_ball_point(x, r))
        seen.add(inside)
    assert seen == {True, False}
    assert grid.query(x)[1] == tree.query(x)[1]


def test_bad_points_are_refused():
    grid = HandGrid.of(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="3 finite"):
        grid.query_ball_point([0.0, np.nan, 0.0], 0.1)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        HandGrid.of(np.zeros((3, 2)))


def test_the_goal_group_is_the_same_with_the_grid_as_with_the_tree():
    """goals._group through HandGrid.ball: the same neurons and the same distances, to the last bit,
    as through the k-d tree and numpy's norm."""
    from types import SimpleNamespace

    from reach.shared.planning import goals
    rng = np.random.default_rng(7)
    hand = rng.normal(0.3, 0.1, size=(30000, 3)).astype(np.float32)
    model = SimpleNamespace(hand=hand, connected=np.sort(rng.choice(10 ** 6, len(hand), replace=False)))
    tree = cKDTree(hand.astype(np.float64))
    grid = HandGrid.of(hand, tree)
    for x in hand[rng.integers(0, len(hand), 40)].astype(np.float64) + 0.002:
        for r in (0.005, 0.03, 0.08):
            idx_t, d_t = goals._group(model, x, r, tree)  # 3.5 mm from a hand: never Unreachable
            idx_g, d_g = goals._group(model, x, r, grid)
            np.testing.assert_array_equal(idx_g, idx_t)
            assert d_g.tobytes() == d_t.tobytes()
    with pytest.raises(goals.Unreachable):
        goals._group(model, np.array([3.0, 3.0, 3.0]), 0.01, grid)


def test_hands_spread_wide_get_larger_cells():
    """A map whose decoded hands spread over metres (an untrained model's) keeps its grid within
    MAX_CELLS and still answers as the k-d tree."""
    from reach.shared.planning import hand_grid
    rng = np.random.default_rng(3)
    pts = rng.uniform(-8.0, 8.0, size=(5000, 3))
    tree = cKDTree(pts)
    grid = HandGrid.of(pts, tree)
    assert grid.starts.size <= hand_grid.MAX_CELLS + 1 and grid.cell > hand_grid.CELL_M
    assert np.shares_memory(grid.pts, tree.data)  # the tree's points, not a copy of them
    for x in pts[:20]:
        np.testing.assert_array_equal(grid.query_ball_point(x, 1.5), np.sort(tree.query_ball_point(x, 1.5)))
