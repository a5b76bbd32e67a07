"""Obstacles on a LEARNED map (the small eight-start fixture of test_properties_learned.py): a
box put on the hand's path of a free reach makes that reach collide; planned with the box as
inhibited neurons, the reach goes around it and its execution in the sim, with the box in the
scene, has no contact.

The box (4 cm cube) sits on the executed hand path of the free plan, half way along it; pairs
where it would hold the target or touch the arm at the start are skipped. Thresholds from the
figures this map gave when the test was written (printed with ``pytest -s``), with a margin.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import scene_from_obstacles

from test_properties_learned import learned  # noqa: F401 - the module fixture

HALF = 0.02  # m, the box's half size
CLEARANCE = 0.03  # m, plan.hand_clearance: the palm around the hand point


def box_on_path(hand: np.ndarray) -> np.ndarray:
    """The point (3,) half way along a hand path (T, 3) by arc length."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(hand, axis=0), axis=1))]
    k = int(np.searchsorted(s, s[-1] / 2))
    return hand[min(k, len(hand) - 1)]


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
