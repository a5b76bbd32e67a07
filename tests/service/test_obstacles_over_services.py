"""Obstacles through the services, as an outside client sees them: a box put on a free reach's
path travels in the plan request; the planner process plans around it, the sim process executes
with it, and the reply's contact count is the sim's. The planner service plans what the
functional core plans in process (the same neurons for the same request), and on a learned
eight-start map most of those plans reach without touching the box while the free plan, executed
in the box's scene, hits it.

The map is the learned-map tests' (tests/unit/test_properties_learned.py: 240 babbled episodes,
seed 11), stored in the services' home; the pairs are its first 12 closed-loop pairs."""

from __future__ import annotations

import numpy as np
import pytest

from reach_pairs import box_on_path, draw_pairs
from reach.services.babbler.run import RunParams, run_local
from reach.services.common import store
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import call, wait_alive
from reach.shared import config
from reach.shared.babbling import babble
from reach.shared.body.collision import CollisionChecker
from reach.shared.body.scene import scene_from_obstacles
from reach.shared.errors import BadRequest
from reach.shared.learning.learn import learn
from reach.shared.planning.reach_planner import ReachPlanner
from reach.shared.wire import codec, keys

SETS = ["ae.max_updates=600"]  # the learned-map tests' OVERRIDES
EPISODES, SEED, N_PAIRS = 240, 11, 12
HALF, CLEARANCE = 0.02, 0.03  # m: the box's half size, plan.hand_clearance (as test_obstacles_learned)


@pytest.mark.slow
def test_a_client_places_a_box_and_the_services_go_around_it(procs, session):
    cfg = config.load(overrides=SETS)
    home = procs.tmp / "home"
    run_local(cfg, home, RunParams("train", EPISODES, 8, SEED))
    model = learn(DatasetStore(home, RunParams("train", EPISODES, 8, SEED).name()).load(), cfg)
    store.save_model(home, model)
    procs.start("sim-0", "reach.services.sim", "--id", "0", sets=SETS)
    procs.start("planner", "reach.services.planner", sets=SETS)
    wait_alive(session, [("sim", "0"), ("planner", "0")], timeout=90)
    core = ReachPlanner(store.load_model(home), cfg.task.dt)  # the same model, in this process
    qs = babble.start_poses(cfg, 8)
    tried = around = blind_hits = grown_first = 0
    for s0, g1, _, _ in draw_pairs(cfg, core, N_PAIRS, seed=123):
        q0 = qs[s0]
        req = {"goal": {"target": g1.tolist()}, "start": {"joints": q0.tolist()}}
        free = call(session, keys.PLANNER_PLAN, {**req, "execute": True}, timeout=60)
        if not free["reached"]:
            continue
        box = [{"box": {"centre": box_on_path(np.asarray(free["executed_hand"])).tolist(), "half_size": [HALF] * 3}}]
        scene = scene_from_obstacles(box, margin=0.01)
        if scene.inside(np.asarray(g1)[None], scene.margin + CLEARANCE)[0] or \
                not CollisionChecker(cfg.robot, scene).is_valid(q0):
            continue
        tried += 1
        blind = call(session, keys.sim(0, "execute"), {"cmd": free["commands"], "start": free["commands"][0, :5],
                                                       "obstacles": box, "margin": 0.01}, timeout=60)
        blind_hits += blind["contacts"] > 0
        obstacle_req = {**req, "obstacles": box, "margin": 0.01, "params": {"hand_clearance": CLEARANCE},
                        "execute": True}
        try:
            mine = core.plan(config.override(cfg, [f"plan.hand_clearance={CLEARANCE}"]).plan, target=g1,
                             start_joints=q0, scene=scene)
        except BadRequest as e:  # every start or goal neuron inhibited: the service refuses it alike
            with pytest.raises(codec.RemoteError) as r:
                call(session, keys.PLANNER_PLAN, obstacle_req, timeout=60)
            assert r.value.code == "bad_request" and r.value.field == e.field == "obstacles"
            continue
        p = call(session, keys.PLANNER_PLAN, obstacle_req, timeout=60)
        assert np.array_equal(p["neurons"], mine.neurons), "the service planned otherwise than the core"
        assert p["n_inhibited"] == int(mine.inhibited.sum()) > 0 and p["clearance_m"] == CLEARANCE
        assert isinstance(p["contacts"], int) and isinstance(p["contact_links"], list)
        assert p["smooth_sigma"] == mine.smooth_sigma  # plan.smooth_check's width, as the core's
        # with an error ladder (each neuron's clearance grown by half its body error first): as the core
        grown = call(session, keys.PLANNER_PLAN, {**obstacle_req, "execute": False,
                                                  "params": {"hand_clearance": CLEARANCE, "error_ladder": [0.5]}})
        mine_grown = core.plan(config.override(cfg, [f"plan.hand_clearance={CLEARANCE}", "plan.error_ladder=[0.5]"]).plan,
                               target=g1, start_joints=q0, scene=scene)
        assert np.array_equal(grown["neurons"], mine_grown.neurons) and grown["error_kappa"] == mine_grown.error_kappa
        grown_first += grown["error_kappa"] == 0.5
        ok = p["reached"] and p["contacts"] == 0 and p["distance_m"] < 0.03
        around += ok
        print(f"pair start {s0}: blind {blind['contacts']} contact steps; around: reached {p['reached']}, "
              f"{p['contacts']} contact steps, {100 * p['distance_m']:.2f} cm")
    print(f"\n{tried} pairs with a box on the path: the free plan collides in {blind_hits}, the services' plan "
          f"around it reaches without contact in {around}")
    assert tried >= 6
    assert blind_hits == tried  # the box is on the free path: the scene bites
    assert around >= tried // 2
    assert grown_first >= 1  # some plan came from the grown clearances (when written: most)
