"""Service handlers called directly with request maps: no processes, no Zenoh. A fake port
records what a service publishes; ``answer`` gives the error reply a caller would get."""

from __future__ import annotations

import numpy as np
import pytest

from reach.services import registry
from reach.services.common.service import Service, answer
from reach.services.common.zenoh_io import NoReply
from reach.services.planner.service import PLAN, STATUS, PlannerService
from reach.services.sim.service import EXECUTE, FK, SimService
from reach.shared import config
from reach.shared.errors import ReachError
from reach.shared.wire import codec, keys

Q0 = np.array([0.3, -0.3, 0.2, 0.8, 0.3])


class FakePort:
    """Publishes into a list; no service answers a call."""

    session = None

    def __init__(self) -> None:
        self.published: list[tuple[str, dict]] = []

    def publish(self, key, msg, reliable=True):
        self.published.append((key, msg))

    def call(self, key, msg=None, timeout=30.0):
        raise NoReply(f"no service answered on {key}")

    def alive(self, timeout=1.0):
        return []


def reply(svc: Service, key: str, msg: dict) -> dict:
    """The decoded reply to ``msg`` on ``key``, as a caller gets it (RemoteError for an error)."""
    schema, fn = svc.handlers()[key]
    ok, out = answer(svc.log, key, schema, fn, codec.encode(msg))
    decoded = codec.decode_raw(out)
    assert ok == ("error" not in decoded)
    return codec.check_reply(decoded)


def error_of(svc: Service, key: str, msg: dict) -> codec.RemoteError:
    with pytest.raises(codec.RemoteError) as e:
        reply(svc, key, msg)
    return e.value


@pytest.fixture(scope="module")
def cfg():
    return config.load(None, [])


@pytest.fixture(scope="module")
def sim(cfg):
    return SimService(cfg, FakePort(), "0")


# --- declarations -----------------------------------------------------------------------------

def test_declared_keys_and_methods():
    assert set(SimService.queryables("3")) == {keys.sim(3, w) for w in ("execute", "fk", "reset", "state", "push")}
    assert list(SimService.publishes("3")) == [keys.sim(3, "stream"), keys.sim(3, "state")]
    assert list(SimService.subscribes("3")) == [keys.sim(3, "command")]
    assert SimService.queryables("3")[keys.sim(3, "execute")][0] is EXECUTE
    assert set(PlannerService.queryables("0")) == {keys.PLANNER_PLAN, keys.PLANNER_STATUS}
    assert PlannerService.queryables("0")[keys.PLANNER_PLAN][0] is PLAN
    assert PlannerService.queryables("0")[keys.PLANNER_STATUS][0] is STATUS
    assert list(PlannerService.subscribes("0")) == [keys.LEARNER_ANNOUNCE]
    for e in registry.SERVICES:
        cls = e.load()
        assert issubclass(cls, Service) and cls.name == e.name and cls.per_sim == e.per_sim
        for key, (schema, method) in cls.queryables("0").items():
            assert isinstance(schema, codec.Schema) and callable(getattr(cls, method)), (key, method)
        for key, method in cls.subscribes("0").items():
            assert callable(getattr(cls, method)), (key, method)


# --- sim --------------------------------------------------------------------------------------

def test_sim_fk_one_and_a_batch(sim):
    one = reply(sim, keys.sim(0, "fk"), {"q": Q0})["hand"]
    batch = reply(sim, keys.sim(0, "fk"), {"q": np.stack([Q0, np.zeros(5)])})["hand"]
    assert one.shape == (1, 3) and batch.shape == (2, 3)
    np.testing.assert_array_equal(batch[0], one[0])
    assert sim.fk({"q": Q0})["hand"].shape == (1, 3)  # the method itself, no codec


@pytest.mark.parametrize("msg, words", [
    ({"q": [1, 2]}, "shape"),
    ({"q": [0, 0, 0, 0, float("nan")]}, "NaN"),
    ({"q": "q"}, "expected"),
])
def test_sim_fk_bad_input(sim, msg, words):
    e = error_of(sim, keys.sim(0, "fk"), msg)
    assert e.code == "bad_request" and e.field == "q" and words in e.message, e


@pytest.mark.parametrize("msg, field, words", [
    ({"cmd": np.zeros((10, 9))}, "cmd", "wrong shape"),
    ({"cmd": np.full((10, 10), np.nan)}, "cmd", "NaN"),
    ({"cmd": np.tile(np.r_[[4.0, 0, 0, 0, 0], np.zeros(5)], (10, 1))}, "cmd", "limit"),
    ({"cmd": np.zeros((10, 10)), "speed": 2}, "speed", "unknown field"),
    ({}, "cmd", "missing"),
])
def test_sim_execute_bad_input(sim, msg, field, words):
    e = error_of(sim, keys.sim(0, "execute"), msg)
    assert e.code == "bad_request" and e.field == field and words in e.message, e


def test_sim_execute_limit_raises_a_reach_error_and_publishes_nothing(cfg):
    port = FakePort()
    svc = SimService(cfg, port, "1")
    with pytest.raises(ReachError) as e:
        svc.execute({"cmd": np.tile(np.r_[[4.0, 0, 0, 0, 0], np.zeros(5)], (10, 1))})
    assert e.value.code == "bad_request" and e.value.field == "cmd"
    assert port.published == []


def test_sim_execute_streams_every_sample(cfg):
    port = FakePort()
    svc = SimService(cfg, port, "2")
    cmd = np.hstack([np.tile(Q0, (20, 1)), np.zeros((20, 5))])
    out = reply(svc, keys.sim(2, "execute"), {"cmd": cmd, "start": Q0})
    assert out["samples"].shape == (20, 23) and out["hand"].shape == (20, 3) and out["final_q"].shape == (5,)
    assert {k for k, _ in port.published} == {keys.sim(2, "stream")}  # no clock runs: start() was not called
    assert [m["k"] for _, m in port.published] == list(range(len(port.published))) and len(port.published) >= 1
    st = reply(svc, keys.sim(2, "state"), {})
    np.testing.assert_allclose(st["q"], out["final_q"])


def test_sim_execute_with_obstacles_reports_contacts_then_goes_back(cfg):
    from reach.shared.body import kinematics
    qa, qb = np.array([0.2, -0.2, 0.0, 0.6, 0.0]), np.array([0.9, -0.6, -0.2, 1.4, 0.6])
    t = np.arange(0.0, 2.0 + 1e-9, cfg.task.dt) / 2.0
    pos = qa + (qb - qa) * (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None]
    vel = (qb - qa) * ((30 * t**2 - 60 * t**3 + 30 * t**4) / 2.0)[:, None]
    cmd = np.hstack([pos, vel])
    mid = kinematics.fk_hand(cmd[len(cmd) // 2, :5])
    box = {"box": {"centre": mid.tolist(), "half_size": [0.04, 0.04, 0.04]}}
    svc = SimService(cfg, FakePort(), "3")
    bare = reply(svc, keys.sim(3, "execute"), {"cmd": cmd, "start": qa})
    assert "contacts" not in bare  # without obstacles the reply is as it was
    hit = reply(svc, keys.sim(3, "execute"), {"cmd": cmd, "start": qa, "obstacles": [box], "margin": 0.01})
    assert hit["contacts"] > 10 and hit["contact_links"] and hit["max_penetration_m"] > 0.0
    assert 0.0 < hit["first_contact_s"] < 1.0
    assert svc.sim.scene is None  # the scene was that execution's only
    again = reply(svc, keys.sim(3, "execute"), {"cmd": cmd, "start": qa})
    np.testing.assert_array_equal(again["samples"], bare["samples"])
    empty = reply(svc, keys.sim(3, "execute"), {"cmd": cmd, "start": qa, "obstacles": []})
    assert empty["contacts"] == 0 and empty["contact_links"] == [] and empty["first_contact_s"] is None
    np.testing.assert_array_equal(empty["samples"], bare["samples"])


@pytest.mark.parametrize("obstacles, margin, field", [
    ([{"box": {"centre": [0.4, 0.2, 0.1], "half_size": [0.03, -0.04, 0.05]}}], 0.01, "obstacles[0].box.half_size"),
    ([{"sphere": {"centre": [0.4, 0.0, 0.0]}}], 0.01, "obstacles[0].sphere.radius"),
    ([{"cube": {}}], 0.01, "obstacles[0]"),
    ({"box": {}}, 0.01, "obstacles"),
    ([], -0.1, "margin"),
])
def test_sim_execute_bad_obstacles_name_the_field(sim, obstacles, margin, field):
    e = error_of(sim, keys.sim(0, "execute"), {"cmd": np.zeros((10, 10)), "obstacles": obstacles, "margin": margin})
    assert e.code == "bad_request" and e.field == field, e


# --- planner ----------------------------------------------------------------------------------

@pytest.fixture
def planner(cfg, tmp_path, monkeypatch):
    monkeypatch.setenv("REACH_HOME", str(tmp_path / "home"))  # an empty run folder: no model
    return PlannerService(cfg, FakePort())


def test_planner_without_a_model(planner):
    assert reply(planner, keys.PLANNER_STATUS, {}) == {"v": 1, "model": None}
    e = error_of(planner, keys.PLANNER_PLAN, {"goal": {"target": [0.4, 0.2, 0.1]}})
    assert e.code == "no_model" and "reach learn" in e.message
    e = error_of(planner, keys.PLANNER_STATUS, {"x": 1})
    assert e.code == "bad_request" and "unknown field" in e.message


@pytest.mark.parametrize("msg, field, words", [
    ({"goal": {"target": [0.4, 0.2]}}, "goal.target", "shape"),
    ({"goal": {"target": [1, 2, 3]}, "params": {"mode": "magic"}}, "params.mode", "unknown value"),
    ({"goal": {"target": [1, 2, 3]}, "params": {"max_step": 0}}, "params.max_step", "outside"),
    ({"goal": {"target": [1, 2, 3]}, "params": {"speed": 1}}, "params.speed", "unknown field"),
    ({"goal": {"target": [1, 2, 3]}, "params": {"smooth": 1}}, "params.smooth", "expected bool"),
    ({"goal": {}}, "goal", "exactly one"),
])
def test_planner_bad_params(planner, msg, field, words):
    e = error_of(planner, keys.PLANNER_PLAN, msg)
    assert e.code == "bad_request" and e.field == field and words in e.message, e


class SimPort(FakePort):
    """Answers sim execute calls with a real Sim service (as a sim process would)."""

    def __init__(self, sim_svc: SimService) -> None:
        super().__init__()
        self.sim_svc, self.calls = sim_svc, []

    def call(self, key, msg=None, timeout=30.0):
        self.calls.append((key, msg))
        schema, fn = self.sim_svc.handlers()[key]
        return fn(schema.check(codec.decode_raw(codec.encode(msg))))


@pytest.fixture
def planner_with_a_map(cfg, tmp_path, monkeypatch):
    from reach.shared.planning.reach_planner import ReachPlanner
    from test_inhibition import diamond_model
    monkeypatch.setenv("REACH_HOME", str(tmp_path / "home"))
    svc = PlannerService(cfg, SimPort(SimService(cfg, FakePort(), "0")))
    svc.planner = ReachPlanner(diamond_model(), cfg.task.dt)
    return svc


BOX_ON_1 = [{"box": {"centre": [0.35, 0.0, 0.0], "half_size": [0.01, 0.01, 0.01]}}]


def test_planner_refuses_a_target_inside_an_obstacle(planner_with_a_map):
    msg = {"goal": {"target": [0.35, 0.0, 0.015]}, "start": {"joints": np.zeros(5)}, "record": False,
           "obstacles": BOX_ON_1, "margin": 0.01}
    e = error_of(planner_with_a_map, keys.PLANNER_PLAN, msg)
    assert e.code == "bad_request" and e.field == "obstacles" and "inside" in e.message, e
    from reach.shared.wire.obstacles import OBSTACLES
    with pytest.raises(ReachError) as err:  # the method itself with a checked request, no codec
        planner_with_a_map.plan({**msg, "goal": {"target": np.array([0.35, 0.0, 0.015])},
                                 "obstacles": OBSTACLES.check(BOX_ON_1, "obstacles")})
    assert err.value.field == "obstacles"
    e = error_of(planner_with_a_map, keys.PLANNER_PLAN, {**msg, "obstacles": [{"sphere": {"centre": [0, 0, 0]}}]})
    assert e.code == "bad_request" and e.field == "obstacles[0].sphere.radius", e


def test_planner_plans_around_obstacles_and_the_sim_executes_with_them(planner_with_a_map):
    msg = {"goal": {"target": [0.40, 0.0, 0.0]}, "start": {"joints": np.zeros(5)}, "record": False,
           "params": {"start_group": 1, "start_fallback": 1, "smooth": False}, "execute": True}
    free = reply(planner_with_a_map, keys.PLANNER_PLAN, msg)
    assert free["neurons"].tolist() == [0, 1, 4] and "contacts" not in free and "n_inhibited" not in free
    assert "obstacles" not in planner_with_a_map.port.calls[-1][1]
    out = reply(planner_with_a_map, keys.PLANNER_PLAN, {**msg, "obstacles": BOX_ON_1, "margin": 0.01})
    assert out["neurons"].tolist() == [0, 2, 3, 4] and out["n_inhibited"] == 1
    key, sent = planner_with_a_map.port.calls[-1]
    assert key == keys.sim(0, "execute") and sent["margin"] == 0.01 and sent["obstacles"] == BOX_ON_1
    assert isinstance(out["contacts"], int) and isinstance(out["contact_links"], list)


def test_planner_plans_with_a_named_stored_model_whatever_is_current(cfg, tmp_path, monkeypatch):
    """``model`` pins the version (a curious run measures with the model it learnt): a stored model
    that is not CURRENT plans, the current one stays loaded, and a missing or bad name is refused."""
    import dataclasses
    from reach.services.common import store
    from reach.shared.planning.reach_planner import ReachPlanner
    from test_inhibition import diamond_model
    home = tmp_path / "home"
    monkeypatch.setenv("REACH_HOME", str(home))
    old = diamond_model()
    store.save_model(home, old, make_current=False)
    svc = PlannerService(cfg, FakePort())
    current = dataclasses.replace(diamond_model(), version="m-current")
    svc.planner = ReachPlanner(current, cfg.task.dt)
    msg = {"goal": {"target": [0.40, 0.0, 0.0]}, "start": {"joints": np.zeros(5)}, "record": False,
           "params": {"start_group": 1, "start_fallback": 1, "smooth": False}}
    assert reply(svc, keys.PLANNER_PLAN, msg)["model"] == "m-current"
    out = reply(svc, keys.PLANNER_PLAN, {**msg, "model": old.version})
    assert out["model"] == old.version and out["neurons"].tolist() == [0, 1, 4]
    assert svc.planner.model.version == "m-current"  # the pinned model did not replace the current one
    e = error_of(svc, keys.PLANNER_PLAN, {**msg, "model": "m-nowhere"})
    assert e.code == "no_model" and e.field == "model" and "m-nowhere" in e.message
    e = error_of(svc, keys.PLANNER_PLAN, {**msg, "model": "../models"})
    assert e.code == "bad_request" and e.field == "model"


# --- babbler, learner, evaluator: what they refuse before any work -----------------------------

def test_babbler_learner_evaluator_refuse_bad_requests(cfg, tmp_path, monkeypatch):
    from reach.services.babbler.service import BabblerService
    from reach.services.evaluator.service import EvaluatorService
    from reach.services.learner.service import LearnerService
    monkeypatch.setenv("REACH_HOME", str(tmp_path / "home"))
    port = FakePort()
    e = error_of(BabblerService(cfg, port), keys.BABBLER_RUN, {"episodes": 5, "starts": 3})
    assert e.code == "bad_request" and e.field == "starts"
    e = error_of(BabblerService(cfg, port), keys.BABBLER_RUN, {"episodes": 5, "starts": 8, "strategy": "zigzag"})
    assert e.code == "bad_request" and e.field == "strategy" and "zigzag" in e.message
    e = error_of(BabblerService(cfg, port), keys.BABBLER_RUN, {"episodes": 5, "starts": 8, "chain_length": 0})
    assert e.code == "bad_request" and e.field == "chain_length"
    e = error_of(BabblerService(cfg, port), keys.BABBLER_RUN,
                 {"episodes": 5, "starts": 8, "kind": "test", "strategy": "chained"})  # test sets: the paper's
    assert e.code == "bad_request" and e.field == "strategy"
    e = error_of(BabblerService(cfg, port), keys.BABBLER_RUN, {"episodes": 5, "starts": 8, "kind": "offarc5",
                                                               "strategy": "curious"})
    assert e.code == "bad_request" and e.field == "strategy"
    e = error_of(BabblerService(cfg, port), keys.BABBLER_RUN,
                 {"episodes": 5, "starts": 8, "strategy": "curious", "curious_batch": 0})
    assert e.code == "bad_request" and e.field == "curious_batch"
    learner = LearnerService(cfg, port)
    assert error_of(learner, keys.LEARNER_TRAIN, {}).code == "no_dataset"
    e = error_of(learner, keys.LEARNER_TRAIN, {"set": ["ae.nope=1"]})
    assert e.code == "bad_request" and e.field == "set"
    assert error_of(learner, keys.LEARNER_MODEL, {}).code == "no_model"
    e = error_of(EvaluatorService(cfg, port), keys.EVALUATOR_RUN, {"experiments": ["E99"]})
    assert e.code == "bad_request" and e.field == "experiments" and "unknown experiment" in e.message
    assert port.published == []


# --- the reply of a failing handler -----------------------------------------------------------

def test_reach_errors_keep_their_code_anything_else_is_internal(planner):
    def broken(req):
        raise KeyError("oops")

    ok, out = answer(planner.log, "k", codec.Schema(), broken, None)
    err = codec.decode_raw(out)["error"]
    assert not ok and err["code"] == "internal" and "KeyError" in err["message"]

    def not_found(req):
        raise ReachError("no such thing", field="x", code="not_here")

    ok, out = answer(planner.log, "k", codec.Schema(), not_found, None)
    assert not ok and codec.decode_raw(out)["error"] == {"code": "not_here", "message": "no such thing", "field": "x"}


def test_a_handler_sees_what_its_request_cost_before_it(planner):
    from reach.services.common.service import request_timing
    seen = []

    def handler(req):
        seen.append(request_timing())
        return {}

    assert answer(planner.log, "k", codec.Schema(), handler, None, queued_s=0.002)[0]
    assert seen[-1]["queued"] == pytest.approx(2.0) and seen[-1]["request_decode"] >= 0.0
    assert answer(planner.log, "k", codec.Schema(), handler, None)[0]
    assert "queued" not in seen[-1] and seen[-1]["request_decode"] >= 0.0  # called directly: no queue
    assert request_timing() == {}  # outside a request
