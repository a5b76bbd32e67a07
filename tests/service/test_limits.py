"""Limits of a deployment, on real processes: a request over zenoh.max_request_bytes is refused
before it is decoded, naming its size and the limit; the default deployment listens on loopback
only (the router's and a service's sockets, read from /proc)."""

from __future__ import annotations

import ipaddress

import numpy as np
import pytest

import flood as FL
import listening as L
from reach.services.common.zenoh_io import call, wait_alive
from reach.shared import config
from reach.shared.wire import codec, keys

Q0 = [0.3, -0.3, 0.2, 0.8, 0.3]


@pytest.fixture
def sim(procs, session):
    procs.start("sim-0", "reach.services.sim", "--id", "0", sets=["zenoh.max_request_bytes=100000"])
    wait_alive(session, [("sim", "0")], timeout=60)
    return procs


def test_a_request_over_the_size_limit_is_refused_naming_size_and_limit(sim, session):
    big = codec.encode({"q": np.tile(Q0, (5000, 1))})  # 200 kB, over the 100 kB limit
    with pytest.raises(codec.RemoteError) as e:
        call(session, keys.sim(0, "fk"), {"q": np.tile(Q0, (5000, 1))})
    assert e.value.code == "bad_request" and e.value.field == "payload"
    assert f"{len(big)} bytes" in e.value.message and "limit of 100000 bytes" in e.value.message
    assert "zenoh.max_request_bytes" in e.value.message
    assert "rejected request on reach/sim/0/fk" in sim.log("sim-0")
    # just under the limit it is served, and the sim keeps serving
    assert call(session, keys.sim(0, "fk"), {"q": np.tile(Q0, (2000, 1))})["hand"].shape == (2000, 3)


def test_the_default_limit_refuses_a_huge_execute(procs, session):
    procs.start("sim-1", "reach.services.sim", "--id", "1")
    wait_alive(session, [("sim", "1")], timeout=60)
    o = FL.oversize(session, 1, config.ZenohConf().max_request_bytes)  # 9 MB of commands, past the 8 MiB default
    assert o.refused == 1 and o.other == [] and o.after_ok


# --- loopback only ------------------------------------------------------------------------------

def test_the_default_deployment_listens_on_loopback_only(procs, session):
    assert ipaddress.ip_address(config.ZenohConf().router.split("/")[1].rsplit(":", 1)[0]).is_loopback
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    wait_alive(session, [("sim", "0")], timeout=60)
    router = L.listening(procs.procs["router"].pid)
    assert ("tcp", "127.0.0.1", procs.port) in router, router
    for name in ("router", "sim-0"):
        for proto, ip, port in L.listening(procs.procs[name].pid):
            assert ipaddress.ip_address(ip).is_loopback, (name, proto, ip, port)
