"""reach.client without services: requests are checked before sending, and a missing router or
service is a clear ReachError."""

import pytest

from reach import client
from reach.shared import config
from reach.shared.errors import BadRequest, ReachError


def test_plan_request_shape_and_params():
    req = client.plan_request([0.45, 0.35, 0.084], start=[0, 0.1, 0.2, 0.3, 0.4], params={"mode": "faithful"},
                              execute=True)
    assert req == {"goal": {"target": [0.45, 0.35, 0.084]}, "execute": True,
                   "start": {"joints": [0.0, 0.1, 0.2, 0.3, 0.4]}, "params": {"mode": "faithful"}}
    assert client.plan_request((1, 2, 3)) == {"goal": {"target": [1.0, 2.0, 3.0]}, "execute": False}


@pytest.mark.parametrize("kw, field", [
    (dict(target=[0.4, 0.2]), "goal.target"),
    (dict(target=[0.4, 0.2, float("nan")]), "goal.target"),
    (dict(target=[0.4, 0.2, 0.1], start=[0.0] * 4), "start.joints"),
    (dict(target=[0.4, 0.2, 0.1], params={"mode": "magic"}), "params.mode"),
    (dict(target=[0.4, 0.2, 0.1], params={"max_step": 0}), "params.max_step"),
    (dict(target=[0.4, 0.2, 0.1], params={"speed": 1.0}), "params.speed"),
])
def test_bad_plan_arguments_name_the_field(kw, field):
    with pytest.raises(BadRequest) as e:
        client.plan_request(**kw)
    assert e.value.field == field and field in str(e.value)


def test_babble_request_defaults_from_the_config():
    cfg = config.load()
    assert client.babble_request(cfg) == dict(episodes=700, starts=1, seed=1, kind="train", strategy="paper")
    assert client.babble_request(cfg, "test", starts=8) == dict(episodes=150 * 8, starts=8, seed=cfg.babble.test_seed, kind="test")
    assert client.babble_request(cfg, "test")["episodes"] == 300
    with pytest.raises(BadRequest, match="babble.starts: 1 or 8"):
        client.babble_request(cfg, starts=3)
    with pytest.raises(BadRequest, match="kind"):
        client.babble_request(cfg, "sometimes")


def test_babble_request_carries_the_strategy():
    cfg = config.load()
    assert client.babble_request(cfg, strategy="chained", chain_length=5)["chain_length"] == 5
    assert client.babble_request(cfg, strategy="random-start")["strategy"] == "random-start"
    chained = config.load(overrides=["babble.strategy=chained"])
    assert client.babble_request(chained)["chain_length"] == chained.babble.chain_length
    assert "strategy" not in client.babble_request(chained, "test")  # test sets start as the paper's
    for kw, field in [(dict(strategy="zigzag"), "babble.strategy"), (dict(chain_length=0), "babble.chain_length"),
                      (dict(kind="heldout", strategy="chained"), "strategy")]:
        with pytest.raises(BadRequest) as e:
            client.babble_request(cfg, **kw)
        assert e.value.field == field, (kw, e.value)


def test_learn_request_checks_against_the_config():
    cfg = config.load()
    assert client.learn_request(cfg, latent_dim=5, variant="fix") == {"latent_dim": 5, "variant": "fix"}
    assert client.learn_request(cfg, "ds", set=["ae.epochs=3"]) == {"dataset": "ds", "set": ["ae.epochs=3"]}
    with pytest.raises(BadRequest, match=r"ae\.latent_dim"):
        client.learn_request(cfg, latent_dim=11)
    with pytest.raises(BadRequest, match=r"bundle\.variant: unknown variant"):
        client.learn_request(cfg, variant="wide")


def test_experiment_request():
    assert client.experiment_request(["E1"], quick=True, out="/x") == dict(experiments=["E1"], quick=True, out="/x")
    with pytest.raises(BadRequest):
        client.experiment_request("E1")


def test_no_router_is_a_clear_error_within_the_connect_timeout():
    from conftest import free_port
    router = f"tcp/127.0.0.1:{free_port()}"
    with pytest.raises(client.NoRouter, match="no router at .*: run `reach up`") as e:
        client.connect(config.load(), router=router, connect_timeout_ms=300)
    assert isinstance(e.value, ReachError) and e.value.code == "no_router"


def test_service_errors_keep_the_remote_code():
    e = client.ServiceError("no model loaded", code="no_model", field="")
    assert str(e) == "[no_model] no model loaded" and e.code == "no_model" and isinstance(e, ReachError)


def test_a_closed_client_refuses_calls():
    c = client.Client(config.load(), None)
    with pytest.raises(ReachError, match="closed"):
        c.plan([0.4, 0.2, 0.1])


def test_no_service_answering_is_a_clear_error():
    import zenoh
    conf = zenoh.Config()  # a lone peer: no router, no scouting, so nothing can answer
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    with client.Client(config.load(), zenoh.open(conf)) as c:
        with pytest.raises(client.NoService, match="no planner answers: start the services with `reach up`"):
            c.call("reach/planner/plan", client.plan_request([0.4, 0.2, 0.1]), timeout=0.5)
        with pytest.raises(client.NoService, match="no learner answers"):
            c.call("reach/learner/train", {}, timeout=0.3, progress_key="reach/learner/progress",
                   progress=lambda done, total, stage: None)
    assert c.session is None


def test_experiment_request_takes_sizes_and_names_a_bad_one():
    req = client.experiment_request(["E8"], out="/x", sizes={"train": 4800})
    assert req["sizes"] == {"train": 4800}
    for bad in ({"train": 0}, {"train": 2.5}, {"trian": 10}, {"test": True}):
        with pytest.raises(BadRequest, match="sizes") as e:
            client.experiment_request(["E8"], sizes=bad)
        assert e.value.field == "sizes"


def test_the_experiment_commands_sizes():
    import argparse
    from reach.services import experiment_commands as commands
    assert commands.sizes_of(argparse.Namespace(train=None, test=None)) is None
    assert commands.sizes_of(argparse.Namespace(train=4800, test=None)) == {"train": 4800}
    with pytest.raises(ValueError, match="--test must be at least 1"):
        commands.sizes_of(argparse.Namespace(train=None, test=0))
