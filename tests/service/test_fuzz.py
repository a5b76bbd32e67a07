"""Fuzzing every queryable of the real services with hypothesis (tests/fuzz_requests.py): 112 bad
requests per queryable, about 1,200 in all; each gets an error reply that names the field (or
the payload), none is ``internal``, and afterwards the service answers a valid request correctly
and its process is still the one that started. benchmarks/campaign_fuzz.py runs 10,000."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_requests as F
from conftest import Procs, free_port
from reach.services.common.zenoh_io import open_session, wait_alive
from reach.shared import config

PER_TARGET = 112  # x 11 queryables = 1,232 requests


@pytest.fixture(scope="module")
def stack(tmp_path_factory, tiny_models):
    tmp = tmp_path_factory.mktemp("fuzz")
    p = Procs(tmp, free_port())
    try:
        p.start("router", "reach.services.router")
        F.start_stack(p, tiny_models)
        with open_session(config.load(None, p.sets), connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), *[(n, "0") for n in F.SERVICES[1:]]], timeout=120)
            yield p, s, F.targets(str(tmp / "eval-out"))
    finally:
        p.stop_all()


@pytest.mark.parametrize("name", list(F.targets("/unused")))
def test_fuzzed_requests_get_errors_naming_the_field_and_the_service_keeps_serving(stack, name):
    procs, session, targets = stack
    t = targets[name]
    proc = procs.procs[F.program(t.service)]
    before = F.valid_answer(session, name)
    seen: list[str | None] = []

    @settings(max_examples=PER_TARGET, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def fuzz(data):
        payload = data.draw(F.payloads(t), label="payload")
        v = F.verdict(F.ask(session, t.key, payload))
        seen.append(v)
        assert v is None, f"{name}: {v}"

    fuzz()
    assert len(seen) >= PER_TARGET
    assert F.valid_answer(session, name) == before
    assert proc.poll() is None  # the same process: it never died (supervisord would hide that)
