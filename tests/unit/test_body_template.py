"""The arm's shape on the learned points (plan.body = template, shared/planning/body_template.py):
its palm is the sim's palm box, its compiled mask is the numpy reference's, and it inhibits a
neuron whose palm side meets an obstacle the points rule lets pass."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reach.shared import config
from reach.shared.body import kinematics, robot
from reach.shared.body.scene import scene_from_obstacles
from reach.shared.planning import body_template, inhibition

RNG = np.random.default_rng(13)
QS = RNG.uniform([-0.3, -1.2, -0.8, 0.4, -1.0], [1.2, 0.2, 0.8, 2.0, 1.0], size=(40, 5))


def _points(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """elbow_wrist (N, 6) and hand (N, 3) of joints q (N, 5), as a map that predicted them exactly would."""
    p = kinematics.joint_positions(q)  # rows shoulder, j2, elbow, wrist, palm, hand
    return np.concatenate([p[:, 2], p[:, 3]], axis=1), p[:, 5]


@pytest.mark.parametrize("grid,layers", [(body_template.PALM_GRID, body_template.PALM_LAYERS), (7, 2)])
def test_the_template_palm_is_the_sims_palm_box(grid, layers):
    """From elbow, wrist and hand alone, the palm's centre and its width axis are those of the
    MJCF's palm geom at the same joints, and every palm sphere lies inside the box; with two
    layers the spheres reach the box's faces across its thickness too."""
    cfg = config.Config()
    m = robot.load_model(cfg.robot)
    d = mujoco.MjData(m)
    g = m.geom("palm_g").id
    np.testing.assert_allclose(m.geom_size[g], robot.PALM_HALF_M)
    ew, hand = _points(QS)
    centre, _, width = body_template.palm_frame(ew, hand)
    spheres, radii = body_template.template_spheres(ew, hand, grid=grid, layers=layers)
    k = grid * grid * layers
    for i, q in enumerate(QS):
        d.qpos[:5] = q
        mujoco.mj_kinematics(m, d)
        R = d.geom_xmat[g].reshape(3, 3)
        np.testing.assert_allclose(centre[i], d.geom_xpos[g], atol=1e-6)
        assert abs(abs(width[i] @ R[:, 1]) - 1.0) < 1e-9  # the box's y axis: its 9 cm width
        local = (spheres[i, -k:] - d.geom_xpos[g]) @ R  # palm spheres in the box's frame
        assert np.all(np.abs(local) + radii[-k:, None] <= np.asarray(robot.PALM_HALF_M) + 1e-9)
        # and together they reach the box's faces: its width and length, and its thickness
        assert np.allclose(np.abs(local).max(axis=0) + radii[-1], robot.PALM_HALF_M)


def test_the_compiled_mask_is_the_spheres_mask():
    """template_mask (the kernel) gives the numpy test of template_spheres, for three kinds of
    obstacle and two clearances; neurons with no row stay free."""
    q = RNG.uniform([-0.3, -1.2, -0.8, 0.4, -1.0], [1.2, 0.2, 0.8, 2.0, 1.0], size=(3000, 5))
    ew, hand = _points(q)
    scene = scene_from_obstacles([{"box": {"centre": [0.35, 0.25, 0.0], "half_size": [0.03, 0.1, 0.02]}},
                                  {"sphere": {"centre": [0.25, 0.3, -0.1], "radius": 0.05}},
                                  {"capsule": {"from": [0.4, 0.0, 0.1], "to": [0.4, 0.4, 0.1], "radius": 0.02}}],
                                 margin=0.01)
    connected = np.arange(len(q)) * 2 + 1
    spheres, radii = body_template.template_spheres(ew, hand)
    gap = (scene.signed_distance(spheres.reshape(-1, 3)).reshape(spheres.shape[:2]) - radii).min(axis=1)
    for clearance in (0.0, 0.03):
        got = body_template.template_mask(hand, ew, connected, 2 * len(q) + 1, scene, clearance)
        want = gap < scene.margin + clearance
        assert 0 < want.sum() < len(q)
        np.testing.assert_array_equal(got[connected], want)
        assert not got[::2].any()


@pytest.mark.parametrize("grid,layers", [(body_template.PALM_GRID, body_template.PALM_LAYERS), (9, 2)])
def test_the_distances_below_the_cap_are_the_spheres_distances(grid, layers):
    """template_distances with a cap: the template's smallest distance (of the numpy spheres) where
    it lies between floor and cap, inf above the cap, below the floor where the reference is; so
    one pass gives every clearance's mask up to the cap. Also for a palm of two layers of spheres."""
    q = RNG.uniform([-0.3, -1.2, -0.8, 0.4, -1.0], [1.2, 0.2, 0.8, 2.0, 1.0], size=(3000, 5))
    ew, hand = _points(q)
    scene = scene_from_obstacles([{"box": {"centre": [0.35, 0.25, 0.0], "half_size": [0.03, 0.1, 0.02]}},
                                  {"capsule": {"from": [0.4, 0.0, 0.1], "to": [0.4, 0.4, 0.1], "radius": 0.02}}],
                                 margin=0.01)
    spheres, radii = body_template.template_spheres(ew, hand, grid=grid, layers=layers)
    gap = (scene.signed_distance(spheres.reshape(-1, 3)).reshape(spheres.shape[:2]) - radii).min(axis=1)
    cap, floor = scene.margin + 0.05, scene.margin
    d = body_template.template_distances(hand, ew, scene, cap, floor, grid=grid, layers=layers)
    mid = (gap >= floor) & (gap < cap)
    assert 100 < mid.sum() and 100 < (gap < floor).sum() and 100 < (gap >= cap).sum()
    np.testing.assert_allclose(d[mid], gap[mid], rtol=0, atol=1e-12)
    assert np.all(d[gap < floor] < floor) and np.all(np.isinf(d[gap >= cap]))
    connected = np.arange(len(q))
    for clearance in (0.0, 0.02, 0.05):
        np.testing.assert_array_equal(inhibition.mask_of(d, connected, len(q), scene.margin + clearance),
                                      gap < scene.margin + clearance)


def test_a_palm_in_line_with_the_forearm_is_seen_by_its_fallback_spheres():
    """Forearm and hand exactly in line (the palm's width has no direction): spheres of the palm
    box's half diagonal across it on its axis stand in, and the part skip keeps them: an obstacle
    4 cm beside the palm's centre is met, one 8 cm beside it is not."""
    elbow, wrist = np.array([0.1, 0.2, 0.0]), np.array([0.3, 0.2, 0.0])
    ew, hand = np.r_[elbow, wrist][None], (wrist + [0.1, 0.0, 0.0])[None]
    centre = wrist + robot.PALM_CENTRE_M * np.array([1.0, 0.0, 0.0])
    hx, hy, _ = robot.PALM_HALF_M
    for offset, want in ((0.04, True), (0.08, False)):
        scene = scene_from_obstacles([{"sphere": {"centre": (centre + [0.0, 0.0, offset]).tolist(), "radius": 0.005}}],
                                     margin=0.01)
        d = body_template.template_distances(hand, ew, scene, 0.05, -1.0)  # floor -1: no early stop, the least
        assert body_template.template_mask(hand, ew, np.array([0]), 1, scene)[0] == want
        # the nearest sphere is the fallback one at the palm's centre, of radius sqrt(hx^2 + hy^2)
        assert abs(d[0] - (offset - 0.005 - np.hypot(hx, hy))) < 1e-12


def test_a_sphere_at_the_palms_side_is_seen_only_by_the_template():
    """An obstacle 3 cm beside the palm's centre across its width (inside the 4.5 cm half width,
    5 cm from the chain): the points rule at the same clearance lets the neuron pass, the template
    inhibits it; moved 9 cm away, neither does."""
    ew, hand = _points(QS[:1])
    centre, _, width = body_template.palm_frame(ew, hand)
    for offset, want in ((0.03, True), (0.09, False)):
        p = centre[0] + (offset + 0.012) * width[0]
        scene = scene_from_obstacles([{"sphere": {"centre": p.tolist(), "radius": 0.012}}], margin=0.005)
        points = inhibition.chain_mask(hand.astype(np.float32), ew.astype(np.float32), np.array([0]), 1, scene)
        template = body_template.template_mask(hand, ew, np.array([0]), 1, scene)
        assert not points[0]
        assert template[0] == want


def test_a_pass_split_over_threads_is_the_pass_in_one_and_survives_a_fork(monkeypatch):
    """body_kernels.split_rows: the template's and the chain's distances (the hand's stay in one thread) of a map above
    MIN_SPLIT rows, split over threads, equal one thread's to the bit; a forked child, which has
    the pool object but not its threads, gets a pool of its own and the same answer."""
    import multiprocessing
    from reach.shared.planning import body_kernels
    q = RNG.uniform([-0.3, -1.2, -0.8, 0.4, -1.0], [1.2, 0.2, 0.8, 2.0, 1.0], size=(2500, 5))
    ew, hand = _points(q)
    ew, hand = np.tile(ew, (10, 1)), np.tile(hand, (10, 1))  # 25,000 rows: above MIN_SPLIT
    assert len(hand) >= body_kernels.MIN_SPLIT
    scene = scene_from_obstacles([{"box": {"centre": [0.35, 0.25, 0.0], "half_size": [0.03, 0.1, 0.02]}}], margin=0.01)
    caps = 0.06 + 0.1 * RNG.uniform(size=len(hand))  # each row its own cap

    def passes() -> list[np.ndarray]:
        return [body_template.template_distances(hand, ew, scene, caps, 0.01),
                inhibition.distances(hand, ew, scene, caps, 0.01), inhibition.distances(hand, None, scene, caps, 0.01)]

    monkeypatch.setattr(body_kernels, "THREADS", 2)
    split = passes()
    calls = []
    real = body_kernels.split_rows
    monkeypatch.setattr(body_kernels, "split_rows", lambda n, run: (calls.append(n), real(n, run)))
    passes()
    assert calls == [len(hand)] * 2
    monkeypatch.setattr(body_kernels, "THREADS", 1)
    for a, b in zip(split, passes()):
        np.testing.assert_array_equal(a, b)
        assert np.isfinite(a).any() and np.isinf(a).any()
    monkeypatch.setattr(body_kernels, "THREADS", 2)
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:  # the parent's pool exists (made above); the child must not wait on its threads
        got = pool.apply_async(body_template.template_distances, (hand, ew, scene, caps, 0.01)).get(timeout=120)
    np.testing.assert_array_equal(got, split[0])


def test_a_scene_of_many_obstacles_gets_the_spheres_distances():
    """With many obstacles each part's spheres are measured against the obstacles the part can come
    near (_near_obstacles) alone: the distances are still the numpy spheres' smallest, below the
    cap, for boxes, spheres and capsules all over the arm's space."""
    rng = np.random.default_rng(5)
    q = rng.uniform([-0.3, -1.2, -0.8, 0.4, -1.0], [1.2, 0.2, 0.8, 2.0, 1.0], size=(1500, 5))
    ew, hand = _points(q)
    lo, hi = hand.min(axis=0), hand.max(axis=0)
    obstacles = []
    for i in range(48):
        c = rng.uniform(lo, hi).tolist()
        kind = i % 3
        obstacles.append({"box": {"centre": c, "half_size": rng.uniform(0.005, 0.03, 3).tolist()}} if kind == 0 else
                         {"sphere": {"centre": c, "radius": float(rng.uniform(0.005, 0.03))}} if kind == 1 else
                         {"capsule": {"from": c, "to": (np.asarray(c) + rng.uniform(-0.05, 0.05, 3)).tolist(),
                                      "radius": float(rng.uniform(0.005, 0.02))}})
    scene = scene_from_obstacles(obstacles, margin=0.005)
    spheres, radii = body_template.template_spheres(ew, hand)
    gap = (scene.signed_distance(spheres.reshape(-1, 3)).reshape(spheres.shape[:2]) - radii).min(axis=1)
    cap = scene.margin + 0.04
    d = body_template.template_distances(hand, ew, scene, cap, -1.0)  # floor -1: no early stop, every distance
    below = gap < cap
    assert 100 < below.sum() < len(q) - 100
    np.testing.assert_allclose(d[below], gap[below], rtol=0, atol=1e-12)
    assert np.isinf(d[~below]).all()


def test_two_layers_of_palm_spheres_see_what_touches_the_palms_corner():
    """An obstacle 2 mm off a corner of the palm box: one layer of spheres of the half thickness
    rounds the corner off by 1.5 cm and leaves it clear at the 1 cm margin; two layers of half the
    radius (7 x 7 each) come within the margin (why E8's planner-arm uses them: the palm touched
    through the gap where the template said 1.0-1.9 cm, docs/measurements/forward_model.md)."""
    from reach.shared.body.scene import Scene, Sphere
    ew, hand = _points(QS[:1])
    c, u, y = body_template.palm_frame(ew, hand)
    n = np.cross(u, y)
    hx, hy, hz = robot.PALM_HALF_M
    corner = c[0] + hz * u[0] + hy * y[0] + hx * n[0]
    out = (u[0] + y[0] + n[0]) / np.sqrt(3.0)
    scene = Scene(obstacles=(Sphere(centre=tuple(map(float, corner + 0.003 * out)), radius=0.001),), margin=0.01)
    one = body_template.template_distances(hand, ew, scene, 0.1, 0.0)[0]
    two = body_template.template_distances(hand, ew, scene, 0.1, 0.0, grid=7, layers=2)[0]
    assert one > scene.margin > two > 0.002  # the box itself is 2 mm away
    # each rounds the corner off by (sqrt(3) - 1) x its spheres' radius (the corner sphere is the nearest)
    assert one == pytest.approx(0.002 + (np.sqrt(3.0) - 1.0) * hx, abs=1e-9)
    assert two == pytest.approx(0.002 + (np.sqrt(3.0) - 1.0) * hx / 2, abs=1e-9)
