"""The planner SIGKILLed mid-query under a real supervisord: every client query ends (a reply,
an error, or none once the router drops the dead session's queries) instead of hanging;
supervisord starts a new planner, which answers the same plan as before. How many seconds that
takes is a campaign figure (benchmarks/campaign_kill.py), not asserted here."""

from __future__ import annotations

import shutil

import pytest

import fault_planner as K
from conftest import free_port
from reach.services.common import supervise
from reach.services.common.zenoh_io import call, open_session
from reach.shared import config
from reach.shared.wire import keys


@pytest.fixture
def deployment(tmp_path, monkeypatch, tiny_models):
    home = tmp_path / "home"
    shutil.copytree(tiny_models, home / "models")
    monkeypatch.setenv("REACH_HOME", str(home))
    monkeypatch.setenv("RERUN", "off")
    cfg = config.load(None, [f"zenoh.router=tcp/127.0.0.1:{free_port()}"])
    try:
        supervise.up(cfg, sims=1, services=("planner",), wait=90)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            yield home, s
    finally:
        supervise.down(cfg)


def test_a_planner_killed_mid_query_ends_every_query_and_comes_back(deployment):
    home, session = deployment
    before = call(session, keys.PLANNER_PLAN, K.PLAN, timeout=30)
    k = K.kill_mid_query(session, home)
    assert k.answered + k.errors + k.unanswered == 24
    assert k.answered < 24  # the kill came while queries were in flight
    seconds, after = K.recover(session, home, k.old_pid)
    assert K.planner_pid(home) not in (0, k.old_pid)
    assert after["model"] == before["model"] and after["neurons"].tolist() == before["neurons"].tolist()
    print(f"\nkilled with {24 - k.answered} in flight: {k.errors} errors, {k.unanswered} unanswered, "
          f"all back {k.returned_s:.2f} s after the kill; a new planner answered after {seconds:.2f} s")
