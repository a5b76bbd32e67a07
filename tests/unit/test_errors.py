"""Every error a user can cause derives from ReachError and carries its wire code."""

import pytest

from reach.services.common import store
from reach.services.common.pipeline import NoDataset
from reach.services.planner.service import PlanError
from reach.shared import config, errors
from reach.shared.babbling import oracle
from reach.shared.body.sim import CommandError
from reach.shared.planning import goals
from reach.shared.wire import codec


@pytest.mark.parametrize("exc, code", [
    (codec.MessageError("goal.target", "wrong shape"), "bad_request"),
    (codec.MessageError("v", "old", code="version"), "version"),
    (config.ConfigError("bundle.phi: must be >= 1"), "bad_request"),
    (CommandError("cmd", "too fast"), "bad_request"),
    (store.DatasetError("bad dataset name"), "bad_dataset"),
    (NoDataset("none stored"), "no_dataset"),
    (PlanError("no_model", "no model loaded"), "no_model"),
    (goals.Unreachable([2.0, 2.0, 2.0], 0.01, 1.5), "unreachable"),
    (oracle.Unreachable([2.0, 0.0, 0.0], 1.3, 1e-4), "ik_unreachable"),
])
def test_rooted_with_a_code(exc, code):
    assert isinstance(exc, errors.ReachError) and exc.code == code


def test_fields_and_messages_read_as_before():
    e = codec.MessageError("goal.target", "wrong shape")
    assert str(e) == "goal.target: wrong shape" and e.field == "goal.target" and e.message == "wrong shape"
    c = CommandError("cmd", "too fast")
    assert str(c) == "cmd: too fast" and c.field == "cmd"
    # the ValueErrors they were stay ValueErrors for callers that catch those
    assert all(isinstance(x, ValueError) for x in (e, c, config.ConfigError("x"), store.DatasetError("x")))


def test_the_two_unreachables_are_distinct():
    assert not issubclass(oracle.Unreachable, goals.Unreachable)
    assert not issubclass(goals.Unreachable, oracle.Unreachable)
    assert oracle.Unreachable.code != goals.Unreachable.code


def test_remote_error_is_client_side_only():
    # a service that forwards a remote error as its own would name the wrong field and service
    assert not isinstance(codec.RemoteError("bad_request", "x"), errors.ReachError)
