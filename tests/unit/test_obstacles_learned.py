"""Obstacles on a LEARNED map (the small eight-start fixture of test_properties_learned.py): a
box put on the hand's path of a free reach makes that reach collide; planned with the box as
inhibited neurons, the reach goes around it and its execution in the sim, with the box in the
scene, has no contact.

The box (4 cm cube) sits on the executed hand path of the free plan, half way along it; pairs
where it would hold the target or touch the arm at the start are skipped. Thresholds from the
figures this map gave when the test was written (printed with ``pytest -s``), with a margin.
The second test puts the box on the forearm's path instead, away from the hand's: only the map
learned with the elbow and wrist (ae.vision = arm) sees it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.shared import config
from reach.shared.body import arm
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import scene_from_obstacles
from reach.shared.errors import BadRequest
from reach.shared.learning.learn import learn
from reach.shared.planning.reach_planner import ReachPlanner

from reach_pairs import box_on_path
from test_properties_learned import EPISODES, OVERRIDES, SEED, learned  # noqa: F401 - the module fixture

HALF = 0.02  # m, the box's half size
CLEARANCE = 0.03  # m, plan.hand_clearance: the palm around the hand point


def test_a_box_on_the_path_is_gone_around_without_contact(learned):  # noqa: F811
    conf = dataclasses.replace(learned.cfg.plan, hand_clearance=CLEARANCE)
    sim, rp = learned.sim, learned.rp
    tried, around, blind_hits = 0, 0, 0
    for s0, g1, _, _ in learned.pairs:
        q0 = learned.qs[s0]
        free = rp.plan(learned.cfg.plan, target=g1, start_joints=q0)
        if not free.reached:
            continue
        ex_free = sim.execute(free.commands, start=free.commands[0, :5])
        centre = box_on_path(ex_free.hand)
        scene = scene_from_obstacles([{"box": {"centre": centre.tolist(), "half_size": [HALF] * 3}}], margin=0.01)
        if scene.inside(np.asarray(g1)[None], scene.margin + CLEARANCE)[0] or \
                not CollisionChecker(learned.cfg.robot, scene).is_valid(q0):
            continue
        tried += 1
        sim.set_scene(scene)
        try:
            blind_hits += sim.execute(free.commands, start=free.commands[0, :5]).contacts > 0
            p = rp.plan(conf, target=g1, start_joints=q0, scene=scene)
            assert not p.inhibited[p.neurons].any()  # never fires an inhibited neuron
            if not p.reached:
                continue
            ex = sim.execute(p.commands, start=p.commands[0, :5])
        finally:
            sim.set_scene(None)
        d = float(np.linalg.norm(ex.final_hand - g1))
        print(f"pair start {s0}: {int(p.inhibited.sum())} inhibited, {ex.contacts} contact steps "
              f"({', '.join(ex.contact_links)}), {100 * d:.2f} cm")
        around += ex.contacts == 0 and d < 0.03
    print(f"\n{tried} pairs with a box on the path: the blind plan collides in {blind_hits}, the plan around the "
          f"box reaches without contact in {around}")
    # when written: 9 pairs, the blind plan collides in 9, around without contact in 6 (the other
    # three find no path around: the small map has few bundles beside the box)
    assert tried >= 6
    assert blind_hits == tried  # the box is on the path: the scene bites
    assert around >= tried // 2


# --- the arm layout: the map sees the forearm (ae.vision = arm) -----------------------------------

ARM_CLEARANCE = 0.04  # m: the forearm capsule's radius (3.5 cm) and a little


@pytest.fixture(scope="module")
def learned_arm(tmp_path_factory) -> ReachPlanner:
    """The same babbling as ``learned`` (its episodes, seed and sizes), learned with ae.vision = arm."""
    cfg = config.load(overrides=OVERRIDES + ["ae.vision=arm"])
    home = tmp_path_factory.mktemp("learned_arm")
    s = run_local(cfg, home, RunParams("train", EPISODES, 8, SEED))
    return ReachPlanner(learn(DatasetStore(home, s.dataset).load(), cfg), cfg.task.dt)


def test_a_box_on_the_forearm_is_gone_around_only_by_the_map_that_sees_the_forearm(learned, learned_arm):  # noqa: F811
    """A box where the forearm passes half way through a free reach, away from the hand's path:
    the hand-only map cannot see it, the arm map inhibits the neurons whose forearm meets it."""
    sim, cfg = learned.sim, learned.cfg
    tried, arm_around, hand_around, blind_hits = 0, 0, 0, 0
    for s0, g1, _, _ in learned.pairs:
        q0 = learned.qs[s0]
        free = learned_arm.plan(cfg.plan, target=g1, start_joints=q0)
        if not free.reached:
            continue
        ex_free = sim.execute(free.commands, start=free.commands[0, :5])
        ew = ex_free.elbow_wrist[len(ex_free.hand) // 2]
        centre = arm.head_to_chest(0.5 * (ew[:3] + ew[3:]))  # the forearm's middle, half way through
        scene = scene_from_obstacles([{"box": {"centre": centre.tolist(), "half_size": [HALF] * 3}}], margin=0.01)
        # away from the hand's whole path (so the hand-only map has nothing to inhibit there), the
        # target outside, the arm clear of it at the start
        if scene.signed_distance(ex_free.hand).min() < 0.06 or not CollisionChecker(cfg.robot, scene).is_valid(q0):
            continue
        tried += 1
        sim.set_scene(scene)
        try:
            blind_hits += sim.execute(free.commands, start=free.commands[0, :5]).contacts > 0
            res = {}
            for name, rp, clearance in (("arm", learned_arm, ARM_CLEARANCE), ("hand", learned.rp, CLEARANCE)):
                conf = dataclasses.replace(cfg.plan, hand_clearance=clearance)
                try:
                    p = rp.plan(conf, target=g1, start_joints=q0, scene=scene)
                except BadRequest:  # every goal or start neuron inhibited
                    res[name] = False
                    continue
                assert not p.inhibited[p.neurons].any()
                ex = sim.execute(p.commands, start=p.commands[0, :5]) if p.reached else None
                res[name] = ex is not None and ex.contacts == 0 and np.linalg.norm(ex.final_hand - g1) < 0.03
        finally:
            sim.set_scene(None)
        arm_around += res["arm"]
        hand_around += res["hand"]
        print(f"pair start {s0}: arm map around without contact {res['arm']}, hand map {res['hand']}")
    print(f"\n{tried} pairs with a box on the forearm's path: the blind plan collides in {blind_hits}; around "
          f"without contact: the arm map {arm_around}, the hand map {hand_around}")
    # when written: 4 pairs, the blind plan collides in 4; around without contact: the arm map 2,
    # the hand map 0 (it inhibits nothing there: the hand never comes near the box)
    assert tried >= 3
    assert blind_hits >= tried - 1  # the box is on the forearm's path: the scene bites
    assert arm_around > hand_around


def test_the_arm_template_needs_the_arm_map_and_its_plans_keep_out(learned, learned_arm):  # noqa: F811
    """plan.body = template on the hand-only map is refused naming plan.body; on the arm map a plan
    around a box on the free reach's path fires no neuron the template inhibits."""
    cfg = learned.cfg
    conf = dataclasses.replace(cfg.plan, body="template")
    for s0, g1, _, _ in learned.pairs:
        q0 = learned.qs[s0]
        free = learned_arm.plan(cfg.plan, target=g1, start_joints=q0)
        centre = box_on_path(learned.sim.execute(free.commands, start=free.commands[0, :5]).hand)
        scene = scene_from_obstacles([{"box": {"centre": centre.tolist(), "half_size": [HALF] * 3}}], margin=0.01)
        if not free.reached or np.linalg.norm(centre - g1) < 0.1 or not CollisionChecker(cfg.robot, scene).is_valid(q0):
            continue
        for sc in (scene, None):  # refused with or without obstacles
            with pytest.raises(BadRequest, match="plan.body") as e:
                learned.rp.plan(conf, target=g1, start_joints=q0, scene=sc)
            assert e.value.field == "plan.body"
        p = learned_arm.plan(conf, target=g1, start_joints=q0, scene=scene)
        points = learned_arm.inhibited(scene, 0.0, "points")
        # the links' and the palm's width: neurons the points rule lets pass are out (the template is
        # no superset: the hand site lies 1.1 cm beyond the palm box, where the sim has no geom)
        assert (p.inhibited & ~points).any()
        assert not p.inhibited[p.neurons].any()
        return
    pytest.fail("no pair with a box on its path away from the target")


def test_plans_of_one_scene_share_one_gathered_mask(learned):  # noqa: F811
    """The planner caches a scene's mask and every plan of that scene and clearance hands the same
    array to the wavefront, so the compact map's gathered copy (PlanGraph.gathered) is made once."""
    rp, cfg = learned.rp, learned.cfg
    conf = dataclasses.replace(cfg.plan, hand_clearance=CLEARANCE)
    (s0, g1, _, _), (s1, g2, _, _) = learned.pairs[:2]
    from reach.shared.body import kinematics
    hands = rp.model.hand.astype(np.float64)  # a sphere on a learned hand position far from both reaches' ends
    ends = np.array([g1, g2, kinematics.fk_hand(learned.qs[s0]), kinematics.fk_hand(learned.qs[s1])])
    centre = hands[np.argmax(np.linalg.norm(hands[:, None] - ends[None], axis=2).min(axis=1))]
    scene = scene_from_obstacles([{"sphere": {"centre": centre.tolist(), "radius": 0.03}}], margin=0.01)
    rp.graph._gathered.clear()
    plans = [rp.plan(conf, target=g, start_joints=learned.qs[s], scene=scene) for s, g in ((s0, g1), (s1, g2))]
    assert plans[0].inhibited is plans[1].inhibited and plans[0].inhibited.any()
    assert [v[0] for v in rp.graph._gathered.values()] == [plans[0].inhibited]  # one mask, gathered once


def _boxed_pairs(learned, n: int = 8):  # noqa: F811
    """(s0, q0, g1, scene) for the first n pairs, each with a box half way along its free reach's
    executed hand path (pairs whose target the box holds left out)."""
    for s0, g1, _, _ in learned.pairs[:n]:
        q0 = learned.qs[s0]
        free = learned.rp.plan(learned.cfg.plan, target=g1, start_joints=q0)
        centre = box_on_path(learned.sim.execute(free.commands, start=free.commands[0, :5]).hand)
        scene = scene_from_obstacles([{"box": {"centre": centre.tolist(), "half_size": [HALF] * 3}}], margin=0.01)
        if not scene.inside(np.asarray(g1)[None], scene.margin)[0]:
            yield s0, q0, g1, scene


def _tries_alone(alone: ReachPlanner, conf, target, q0, scene, rungs, kappas=(0.0,)):
    """What ReachPlanner.plan should return, try by try: for each kappa, each rung without the
    entry then with it, each planned alone (the planner's masks and distances cleared first); the
    first that reaches, else the last one planned (None if every try was refused)."""
    want = None
    for kappa in kappas:
        for c, way in [(c, "none") for c in rungs] + [(c, "nearest") for c in rungs]:
            alone._inhibited.clear()
            alone._distances.clear()
            try:
                want = alone._plan_once(dataclasses.replace(conf, hand_clearance=c, entry=way), target=target,
                                        start_joints=q0, scene=scene, entry_clearance=rungs[0], kappa=kappa)
            except BadRequest:
                continue
            if want.reached:
                return want
    return want


def test_the_ladder_s_tries_sharing_their_images_plan_as_each_alone(learned):  # noqa: F811
    """plan() with a clearance ladder computes the start and goal images once for all its tries;
    each try planned alone (its own images, a fresh planner, no shared distances) gives the same
    answer: the first that reaches is the ladder's plan, neuron for neuron."""
    cfg = learned.cfg
    rungs = (0.06, 0.03, 0.0)
    conf = dataclasses.replace(cfg.plan, hand_clearance=rungs[-1], clearance_ladder=rungs[:-1], entry="nearest")
    alone = ReachPlanner(learned.rp.model, cfg.task.dt)
    checked = lower = 0
    for s0, q0, g1, scene in _boxed_pairs(learned):
        got = learned.rp.plan(conf, target=g1, start_joints=q0, scene=scene)
        want = _tries_alone(alone, conf, g1, q0, scene, rungs)
        assert want is not None
        print(f"pair start {s0}: clearance {got.clearance}, reached {got.reached}")
        assert got.clearance == want.clearance and got.reached == want.reached
        np.testing.assert_array_equal(got.neurons, want.neurons)
        np.testing.assert_array_equal(got.commands, want.commands)
        checked += 1
        lower += got.clearance < rungs[0]
    assert checked >= 4
    assert lower >= 1  # some plan took more than one try (when written: 8 pairs, 2 below the first rung, one of them through every try)


def test_the_error_ladder_grows_each_neuron_s_clearance_by_its_own_body_error(learned_arm):  # noqa: F811
    """kappa > 0: a neuron is inhibited when its template comes within margin + clearance + kappa x
    its body error (Model.body_error) of an obstacle: exactly that set, more than at kappa = 0."""
    from reach.shared.planning import body_template
    rp = learned_arm
    hands = rp.model.hand.astype(np.float64)
    scene = scene_from_obstacles([{"sphere": {"centre": np.median(hands, axis=0).tolist(), "radius": 0.03}}], margin=0.01)
    # the reference: every distance exactly, up to 1 m (not the planner's cached ones)
    d = body_template.template_distances(hands, rp.elbow_wrist(), scene, 1.0, 0.0)
    err = rp.model.body_error.astype(np.float64)
    rp._inhibited.clear()
    rp._distances.clear()
    masks = {}
    for kappa in (0.0, 0.5):  # kappa 0 measures only up to margin + clearance: 0.5 must measure further
        want = np.zeros(rp.graph.n, bool)
        want[rp.model.connected[d < scene.margin + 0.01 + kappa * err]] = True
        masks[kappa] = rp.inhibited(scene, 0.01, "template", kappa=kappa)
        np.testing.assert_array_equal(masks[kappa], want)
    assert masks[0.0].any() and masks[0.5].sum() > masks[0.0].sum() and not (masks[0.0] & ~masks[0.5]).any()
    # each neuron was measured as far as its own clearance grows (cap + kappa x its error), not the
    # largest error's: beyond it inf, below it the exact distance; kappa 0 then reuses that pass
    cap, kappa, kept = rp._distances[(scene, "template", "decoded", (5, 1))]
    assert (cap, kappa) == (scene.margin + 0.01, 0.5)
    own = cap + kappa * err
    far = d >= own
    assert far.any() and np.isinf(kept[far]).all() and np.isfinite(kept[~far]).all()
    near = (d < own) & (d >= scene.margin)
    np.testing.assert_array_equal(kept[near], d[near])
    assert (d[far] < cap + kappa * err.max()).any()  # a cap grown by the largest error would have measured these
    rp._inhibited.clear()
    np.testing.assert_array_equal(rp.inhibited(scene, 0.01, "template", kappa=0.0), masks[0.0])
    assert rp._distances[(scene, "template", "decoded", (5, 1))][2] is kept  # not measured again


def test_an_error_ladder_tries_the_grown_clearances_first_then_plans_as_without(learned):  # noqa: F811
    """plan.error_ladder = (0.5,): every try of the clearance ladder with each neuron's clearance
    grown by half its body error, then every try again without; the first that reaches is the
    plan (ReachPlan.error_kappa says which), as each try planned alone gives it."""
    cfg = learned.cfg
    rungs = (0.03, 0.0)
    conf = dataclasses.replace(cfg.plan, hand_clearance=rungs[-1], clearance_ladder=rungs[:-1], entry="nearest",
                               error_ladder=(0.5,))
    alone = ReachPlanner(learned.rp.model, cfg.task.dt)
    kappas = []
    for s0, q0, g1, scene in _boxed_pairs(learned):
        got = learned.rp.plan(conf, target=g1, start_joints=q0, scene=scene)
        want = _tries_alone(alone, conf, g1, q0, scene, rungs, kappas=(0.5, 0.0))
        assert (got.error_kappa, got.clearance, got.reached) == (want.error_kappa, want.clearance, want.reached)
        np.testing.assert_array_equal(got.neurons, want.neurons)
        kappas.append(got.error_kappa)
    assert len(kappas) >= 4 and 0.5 in kappas  # most plans reach with the grown clearances


def test_an_error_ladder_needs_a_model_that_keeps_its_body_error(learned):  # noqa: F811
    cfg = learned.cfg
    old = ReachPlanner(dataclasses.replace(learned.rp.model, body_error=None), cfg.task.dt)
    s0, g1, _, _ = learned.pairs[0]
    conf = dataclasses.replace(cfg.plan, error_ladder=(0.5,))
    far = (np.asarray(g1) + np.array([0.0, 0.0, 0.3])).tolist()  # an obstacle well away from the target
    scene = scene_from_obstacles([{"sphere": {"centre": far, "radius": 0.02}}], margin=0.01)
    with pytest.raises(BadRequest, match="body error") as e:
        old.plan(conf, target=g1, start_joints=learned.qs[s0], scene=scene)
    assert e.value.field == "plan.error_ladder"
    assert old.plan(conf, target=g1, start_joints=learned.qs[s0]).neurons.size  # no scene: nothing to grow


def test_around_obstacles_the_smoothing_is_no_wider_than_the_map_finds_clear(learned, learned_arm):  # noqa: F811
    """plan.smooth_check (the default): the same neurons as without it, and a path the map sees
    leave clear territory when smoothed is smoothed less, or not at all; free space: no change.
    Both maps, the box of the other tests and one twice its size, clearances 0 and 1 cm (when
    written: 9 of 74 reached plans flagged, most at clearance 0)."""
    from reach.shared.planning import entry
    cfg, narrowed, n = learned.cfg, 0, 0
    boxed = list(_boxed_pairs(learned, 40))
    for rp, body in ((learned.rp, "points"), (learned_arm, "template")):
        for clearance, half, (s0, q0, g1, small) in [(c, h, b) for c in (0.0, 0.01) for h in (HALF, 2 * HALF)
                                                     for b in boxed]:
            box = small.obstacles[0]
            scene = scene_from_obstacles([{"box": {"centre": list(map(float, box.centre)), "half_size": [half] * 3}}],
                                         margin=small.margin)
            conf = dataclasses.replace(cfg.plan, hand_clearance=clearance, body=body)
            off = dataclasses.replace(conf, smooth_check=False)
            try:
                on, was = (rp.plan(c, target=g1, start_joints=q0, scene=scene) for c in (conf, off))
            except BadRequest:
                continue
            np.testing.assert_array_equal(on.neurons, was.neurons)
            if not on.reached:  # a path of a neuron or two: nothing to smooth
                continue
            n += 1
            clear = lambda q: entry.path_is_clear(q, rp.posture_neurons, on.inhibited)  # noqa: E731
            assert was.smooth_sigma == conf.smooth_sigma
            if clear(was.planned_q):
                assert on.smooth_sigma == conf.smooth_sigma and np.array_equal(on.commands, was.commands)
            else:
                narrowed += 1
                assert on.smooth_sigma < conf.smooth_sigma and (on.smooth_sigma == 0 or clear(on.planned_q))
        free_on, free_off = (rp.plan(c, target=g1, start_joints=q0) for c in (conf, off))
        assert np.array_equal(free_on.commands, free_off.commands) and free_on.smooth_sigma == conf.smooth_sigma
    print(f"\n{n} reached plans around a box, {narrowed} smoothed less")
    assert n >= 30 and narrowed >= 3


def test_a_plan_with_plan_body_source_forward_inhibits_on_the_forward_body_of_an_arm_map(learned, learned_arm):  # noqa: F811
    """The arm layout's forward body (Model.forward_body (Nc, 3, 3): elbow, wrist, hand) is what a
    plan with plan.body_source = forward inhibits on, with the template on it; the decoder's body
    stays what a plan without it inhibits on. The forward body here is the decoder's with the wrist
    moved 3 cm (a stand-in that differs from it where it matters: the forearm and the palm)."""
    from reach.shared.planning import body_template
    m = learned_arm.model
    ew = learned_arm.elbow_wrist().astype(np.float64).reshape(-1, 2, 3)
    fb = np.concatenate([ew, m.hand.astype(np.float64)[:, None]], axis=1)
    fb[:, 1] += [0.0, 0.0, 0.03]
    rp = ReachPlanner(dataclasses.replace(m, forward_body=fb.astype(np.float32)), learned.cfg.task.dt)
    hand, ew_f = rp.bodies("forward")
    np.testing.assert_array_equal(hand, fb[:, 2].astype(np.float32))
    np.testing.assert_array_equal(ew_f, fb[:, :2].reshape(-1, 6).astype(np.float32))
    conf = dataclasses.replace(learned.cfg.plan, body="template", hand_clearance=0.01)
    for s0, g1, _, _ in learned.pairs:
        q0 = learned.qs[s0]
        free = rp.plan(conf, target=g1, start_joints=q0)
        if not free.reached or len(free.neurons) < 6:
            continue
        # a sphere on the forward wrist of a neuron half way along the free plan
        row = int(rp.row(free.neurons[len(free.neurons) // 2:][:1])[0])
        scene = scene_from_obstacles([{"sphere": {"centre": fb[row, 1].tolist(), "radius": 0.02}}], margin=0.01)
        if scene.inside(np.asarray(g1)[None], scene.margin + 0.05)[0]:
            continue
        break
    else:
        pytest.fail("no free plan to put the sphere on")
    checked = []
    for source, (h, e) in (("forward", (fb[:, 2], fb[:, :2].reshape(-1, 6))), ("decoded", (m.hand, learned_arm.elbow_wrist()))):
        d = body_template.template_distances(np.asarray(h, np.float64), np.asarray(e, np.float64), scene, 1.0, 0.0)
        want = np.zeros(rp.graph.n, bool)
        want[m.connected[d < scene.margin + 0.01]] = True
        try:
            p = rp.plan(dataclasses.replace(conf, body_source=source), target=g1, start_joints=q0, scene=scene)
        except BadRequest:
            continue  # every start or goal neuron inhibited: the mask is checked below all the same
        np.testing.assert_array_equal(p.inhibited, want)
        assert not p.inhibited[p.neurons].any()
        checked.append(source)
    assert checked == ["forward", "decoded"]  # both planned (when written)
    masks = {s: rp.inhibited(scene, 0.01, "template", source=s) for s in ("forward", "decoded")}
    assert masks["forward"][int(m.connected[row])]  # the neuron the sphere sits on, by its forward wrist
    assert (masks["forward"] != masks["decoded"]).any()
