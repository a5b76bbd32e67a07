"""The secured deployment (issue 15; services/common/secure.py): TLS, a password per service and
access control on the router. A client without a password, with a wrong one, or over plain TCP
is refused; an authenticated client plans, babbles and learns through the services, but cannot
execute on a sim, serve reach/planner/plan or publish a model announcement."""

from __future__ import annotations

import json
import shutil
import time

import pytest
import zenoh

from conftest import Procs, free_port
from reach.services.common import secure
from reach.services.common.zenoh_io import NoReply, call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import codec, keys

PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": [0.3, -0.3, 0.2, 0.8, 0.3]}, "record": False}


@pytest.fixture(scope="module")
def stack(tmp_path_factory, tiny_models):
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed: the test CA cannot be made")
    tmp = tmp_path_factory.mktemp("secure")
    d = secure.make(tmp / "secure")
    port = free_port()
    procs = Procs(tmp, port)
    procs.sets = [f"zenoh.router=tls/localhost:{port}", f"zenoh.secure_dir={d}"]
    shutil.copytree(tiny_models.parent, tmp / "home", dirs_exist_ok=True)
    try:
        procs.start("router", "reach.services.router")
        procs.start("sim-0", "reach.services.sim", "--id", "0")
        for name in ("babbler", "learner", "planner"):
            procs.start(name, f"reach.services.{name}")
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, [("sim", "0"), ("babbler", "0"), ("learner", "0"), ("planner", "0")], timeout=90)
            yield dict(cfg=cfg, session=s, port=port, dir=d, procs=procs)
    finally:
        procs.stop_all()


def bare(port: int, proto: str = "tls", ca: str | None = None, user: str | None = None, pw: str | None = None):
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([f"{proto}/localhost:{port}"]))
    c.insert_json5("connect/timeout_ms", "3000")
    c.insert_json5("scouting/multicast/enabled", "false")
    if ca:
        c.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(ca))
    if user:
        c.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        c.insert_json5("transport/auth/usrpwd/password", json.dumps(pw))
    return zenoh.open(c)


def test_a_client_without_credentials_tls_or_the_right_password_is_refused(stack):
    port, ca = stack["port"], str(stack["dir"] / "ca.pem")
    pw = (stack["dir"] / "passwords" / "client").read_text().strip()
    for how in (dict(ca=ca), dict(ca=ca, user="client", pw="not-the-password"), dict(proto="tcp", user="client", pw=pw),
                dict(user="client", pw=pw)):  # no password; a wrong one; plain TCP; TLS without our CA
        with pytest.raises(zenoh.ZError):
            bare(port, **how)
    with bare(port, ca=ca, user="client", pw=pw) as ok:  # the right ones
        assert list(ok.get(keys.PLANNER_STATUS, payload=codec.encode({}), timeout=10))


def test_an_authenticated_client_plans_babbles_and_learns(stack):
    s = stack["session"]
    p = call(s, keys.PLANNER_PLAN, PLAN, timeout=60)
    assert p["neurons"].size > 0
    out = call(s, keys.BABBLER_RUN, {"episodes": 8, "starts": 8, "seed": 51, "kind": "train"}, timeout=300)
    assert out["episodes"] == 8
    v = call(s, keys.LEARNER_TRAIN, {"dataset": out["dataset"], "set": ["ae.max_updates=100"]}, timeout=300)["version"]
    deadline = time.monotonic() + 30
    while call(s, keys.PLANNER_STATUS, {}, timeout=30)["model"] != v:  # the learner's announcement reached it
        assert time.monotonic() < deadline, "the planner never loaded the new model"
        time.sleep(0.2)


def test_a_client_cannot_use_the_sims_impersonate_the_planner_or_announce_a_model(stack):
    s, cfg = stack["session"], stack["cfg"]
    with pytest.raises(NoReply):  # the sims' queryables never see a client's query
        call(s, keys.sim(0, "execute"), {"cmd": [[0.3, -0.3, 0.2, 0.8, 0.3] + [0.0] * 5] * 3}, timeout=3)
    with open_session(cfg, connect_timeout_ms=10000) as stranger:
        fake = stranger.declare_queryable(keys.PLANNER_PLAN, lambda q: q.reply(q.key_expr, b"impostor"))
        heard: list = []
        sub = s.declare_subscriber(keys.LEARNER_ANNOUNCE, lambda m: heard.append(m))
        time.sleep(0.5)
        replies = list(s.get(keys.PLANNER_PLAN, payload=codec.encode(PLAN), timeout=30))
        assert len(replies) == 1 and replies[0].ok is not None
        assert codec.decode_raw(replies[0].ok.payload.to_bytes())["neurons"].size > 0  # the real planner's
        before = call(s, keys.PLANNER_STATUS, {}, timeout=30)["model"]
        stranger.put(keys.LEARNER_ANNOUNCE, codec.encode({"version": "m-forged", "metrics": {}, "online": False}))
        time.sleep(1.0)
        assert heard == [] and call(s, keys.PLANNER_STATUS, {}, timeout=30)["model"] == before
        sub.undeclare()
        fake.undeclare()
