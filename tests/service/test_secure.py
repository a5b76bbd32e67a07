"""The secured deployment (issue 15; services/common/secure.py): TLS, a password per service and
access control on the router (tests/secure_calls.py; benchmarks/campaign_secure.py counts many
calls of each kind). A client without a password, with a wrong one, or over plain TCP is refused;
an authenticated client plans, babbles and learns through the services, but cannot execute on a
sim, serve reach/planner/plan or publish a model announcement."""

from __future__ import annotations

import shutil

import pytest

import secure_calls as C


@pytest.fixture(scope="module")
def stack(tmp_path_factory, tiny_models):
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed: the test CA cannot be made")
    with C.stack(tmp_path_factory.mktemp("secure"), tiny_models.parent) as st:
        yield st


def test_a_client_without_credentials_tls_or_the_right_password_is_refused(stack):
    for name, how in C.refused_ways(stack["dir"]).items():
        assert C.connect_refused(stack["port"], how), name
    assert C.connect_accepted(stack["port"], stack["dir"])  # the right ones


def test_an_authenticated_client_plans_babbles_and_learns(stack):
    s = stack["session"]
    assert C.plans(s)
    out = C.babbles(s, seed=51)
    C.learns(s, out["dataset"])


def test_a_client_cannot_use_the_sims_impersonate_the_planner_or_announce_a_model(stack):
    s, cfg = stack["session"], stack["cfg"]
    assert C.sim_calls_refused(s, ["execute"]) == [True]  # the sims' queryables never see a client's query
    assert C.impersonation_refused(cfg, s)
    assert C.announces_refused(cfg, s, 1) == 1
