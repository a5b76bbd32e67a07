"""The planner's ``params`` schema is derived from PlanConf (codec.schema_of): it accepts every
field, refuses what the configuration refuses, and is the schema the planner used to type by hand."""

import dataclasses

import pytest

from reach.shared import config
from reach.shared.wire import codec

# The planner's hand-typed schema before it was derived (services/planner/__main__.py): the
# derived one must accept and refuse exactly what it did.
HAND_TYPED = codec.Schema(optional={
    "mode": codec.Scalar(str, ("default", "faithful")), "eta_B": codec.Scalar(float, lo=0.0),
    "tau_B": codec.Scalar(float, lo=1e-9), "lam": codec.Scalar(float), "max_step": codec.Scalar(int, lo=1, hi=100000),
    "spread_per_step": codec.Scalar(int, lo=1, hi=10000), "goal_radius": codec.Scalar(float, lo=1e-4, hi=1.0),
    "goal_seed_waves": codec.Scalar(int, lo=0, hi=1000), "reach_tolerance": codec.Scalar(float, lo=1e-4, hi=1.0),
    "start_group": codec.Scalar(int, lo=1, hi=1000), "start_fallback": codec.Scalar(int, lo=1, hi=1000),
    "max_waves": codec.Scalar(int, lo=1, hi=100000), "smooth": codec.Scalar(bool),
    "smooth_sigma": codec.Scalar(float, lo=0.0), "smooth_check": codec.Scalar(bool)})
# fields added since, with what the planner's wire accepts for them
ADDED = {"hand_clearance": codec.Scalar(float, lo=0.0, hi=0.2),
         "mode": codec.Scalar(str, ("default", "faithful", "faithful-group", "weighted")),
         "facility": codec.Scalar(float, lo=0.0, hi=100.0),
         "entry": codec.Scalar(str, ("none", "nearest")), "entry_max_rad": codec.Scalar(float, lo=0.0, hi=10.0),
         "clearance_ladder": codec.Items(codec.Scalar(float, lo=0.0, hi=0.2)),
         "error_ladder": codec.Items(codec.Scalar(float, lo=0.0, hi=10.0)),
         "body": codec.Scalar(str, ("points", "template")),
         "body_source": codec.Scalar(str, ("decoded", "forward")),
         "palm_grid": codec.Scalar(int, lo=2, hi=15), "palm_layers": codec.Scalar(int, lo=1, hi=4)}


def test_derived_schema_is_the_hand_typed_one():
    derived = codec.schema_of(config.PlanConf)
    assert derived == codec.Schema(optional={**HAND_TYPED.optional, **ADDED})


def test_derived_schema_accepts_every_planconf_field():
    conf = config.PlanConf()
    params = {f.name: getattr(conf, f.name) for f in dataclasses.fields(conf)}
    out = codec.schema_of(config.PlanConf).check(params, "params")
    assert out == params
    assert dataclasses.replace(conf, **out) == conf


def test_planner_uses_the_derived_schema():
    from reach.services.planner.service import PARAMS, PLAN
    assert PARAMS == codec.schema_of(config.PlanConf) and PLAN.optional["params"] is PARAMS


@pytest.mark.parametrize("params, field, words", [
    ({"mode": "magic"}, "params.mode", "unknown value 'magic'"),
    ({"max_step": 0}, "params.max_step", "outside"),
    ({"goal_radius": 2.0}, "params.goal_radius", "outside"),
    ({"smooth": 1}, "params.smooth", "expected bool"),
    ({"max_step": 1.5}, "params.max_step", "expected int"),
    ({"eta": 0.1}, "params.eta", "unknown field"),
])
def test_bad_params_are_refused_naming_the_field(params, field, words):
    with pytest.raises(codec.MessageError, match=words) as e:
        codec.schema_of(config.PlanConf).check(params, "params")
    assert e.value.field == field


def test_unknown_mode_in_a_plan_request_names_the_field():
    from reach.services.planner.service import PLAN
    msg = codec.encode({"goal": {"target": [0.4, 0.2, 0.1]}, "params": {"mode": "magic"}})
    with pytest.raises(codec.MessageError) as e:
        codec.decode(msg, PLAN)
    assert e.value.field == "params.mode" and "default" in str(e.value)


def test_open_lower_bound():
    s = codec.Scalar(float, lo=0.0, lo_open=True)
    assert s.check(1e-12, "x") == 1e-12
    with pytest.raises(codec.MessageError, match=r"outside \(0.0"):
        s.check(0.0, "x")


def test_a_tuple_field_is_a_bounded_list():
    schema = codec.schema_of(config.PlanConf)
    assert schema.check({"clearance_ladder": [0.05, 0.03]}, "params") == {"clearance_ladder": (0.05, 0.03)}
    with pytest.raises(codec.MessageError, match=r"params.clearance_ladder\[1\]"):
        schema.check({"clearance_ladder": [0.05, -0.1]}, "params")
    with pytest.raises(codec.MessageError, match="list of numbers"):
        schema.check({"clearance_ladder": 0.05}, "params")
