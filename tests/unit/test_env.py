"""reach.shared.env: every REACH_* / RERUN variable in one dataclass, read when asked."""

import pytest

from reach.shared.env import Env
from reach.shared.errors import BadRequest


def test_unset_and_empty_variables_are_none():
    assert Env.from_environ({}) == Env()
    assert Env.from_environ({"REACH_HOME": "", "REACH_RERUN_PORT": "", "RERUN": ""}) == Env()


def test_every_variable_has_a_field():
    environ = {"REACH_HOME": "/h", "REACH_RERUN_DIR": "/d", "REACH_RERUN_PROXY": "rerun+http://x:1/proxy",
               "REACH_RERUN_PORT": "9000", "REACH_RERUN_PLAN_FRAMES": "0", "REACH_RERUN_PLAN_POINTS": "7",
               "REACH_RERUN_PLAN_BUDGET": "70", "RERUN": "OFF", "RERUN_CLI_PATH": "/bin/rerun"}
    e = Env.from_environ(environ)
    assert e == Env(home="/h", rerun_dir="/d", rerun_proxy="rerun+http://x:1/proxy", rerun_port=9000,
                    rerun_plan_frames=0, rerun_plan_points=7, rerun_plan_budget=70, rerun_off=True,
                    rerun_cli_path="/bin/rerun")
    assert set(Env.NAMES.values()) == set(environ)
    assert not Env.from_environ({"RERUN": "on"}).rerun_off


def test_a_bad_integer_names_the_variable():
    with pytest.raises(BadRequest, match="REACH_RERUN_PORT: expected an integer") as e:
        Env.from_environ({"REACH_RERUN_PORT": "high"})
    assert e.value.field == "REACH_RERUN_PORT"


def test_reads_the_environment_when_called(monkeypatch):
    from reach.services.common import supervise, viz
    from reach.shared import config
    monkeypatch.setenv("REACH_HOME", "/tmp/reach-env-test")
    monkeypatch.setenv("REACH_RERUN_PORT", "9111")
    assert Env.from_environ().home == "/tmp/reach-env-test"
    assert str(supervise.home_dir(config.Config())) == "/tmp/reach-env-test"
    assert viz.proxy_port() == 9111
    monkeypatch.delenv("REACH_RERUN_PORT")
    assert viz.proxy_port() == viz.PROXY_PORT
    monkeypatch.setenv("RERUN", "off")
    assert viz.Recorder.from_env("x") is None
