"""The secured deployment's calls (issue 15, security), shared by tests/service/test_secure.py
(each call once) and benchmarks/campaign_secure.py (each many times).

``stack`` brings up the secured services (a test CA and passwords made by
services/common/secure.py, TLS, the router's access rules) with a tiny model on a free port.
``bare`` opens a session as a stranger would (its own protocol, CA, user and password);
``REFUSED`` lists the ways a client without the right credentials tries to connect. The other
functions each make one call an authenticated client must not be able to make and say whether it
was refused.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import zenoh

from conftest import Procs, free_port
from reach.services.common import secure
from reach.services.common.zenoh_io import call, open_session, wait_alive
from reach.shared import config
from reach.shared.wire import codec, keys

PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": [0.3, -0.3, 0.2, 0.8, 0.3]}, "record": False}
EXECUTE = {"cmd": [[0.3, -0.3, 0.2, 0.8, 0.3] + [0.0] * 5] * 3}
SERVICES = [("sim", "0"), ("babbler", "0"), ("learner", "0"), ("planner", "0")]


@contextlib.contextmanager
def stack(tmp: Path, tiny_home: Path) -> Iterator[dict[str, Any]]:
    """Router (TLS, passwords, access rules), sim 0, babbler, learner, planner on a copy of
    ``tiny_home``; yields cfg, session (the client user's), port, dir (the secure folder), procs."""
    d = secure.make(tmp / "secure")
    port = free_port()
    procs = Procs(tmp, port)
    procs.sets = [f"zenoh.router=tls/localhost:{port}", f"zenoh.secure_dir={d}"]
    shutil.copytree(tiny_home, tmp / "home", dirs_exist_ok=True)
    try:
        procs.start_core()
        cfg = config.load(None, procs.sets)
        with open_session(cfg, connect_timeout_ms=10000) as s:
            wait_alive(s, SERVICES, timeout=90)
            yield dict(cfg=cfg, session=s, port=port, dir=d, procs=procs)
    finally:
        procs.stop_all()


def bare(port: int, proto: str = "tls", ca: str | None = None, user: str | None = None,
         pw: str | None = None) -> zenoh.Session:
    """A session opened by hand, not through the project's configuration."""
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


def refused_ways(d: Path) -> dict[str, dict[str, Any]]:
    """How a client without the right credentials tries to connect: kwargs of ``bare``."""
    ca, pw = str(d / "ca.pem"), (d / "passwords" / "client").read_text().strip()
    return {"no password": dict(ca=ca), "wrong password": dict(ca=ca, user="client", pw="not-the-password"),
            "plain TCP": dict(proto="tcp", user="client", pw=pw), "TLS without our CA": dict(user="client", pw=pw)}


def connect_refused(port: int, how: dict[str, Any]) -> bool:
    """True when a session opened ``how`` is refused."""
    try:
        bare(port, **how).close()
    except zenoh.ZError:
        return True
    return False


def connect_accepted(port: int, d: Path) -> bool:
    """The client user with the right password and our CA connects and sees the planner."""
    pw = (d / "passwords" / "client").read_text().strip()
    with bare(port, ca=str(d / "ca.pem"), user="client", pw=pw) as ok:
        return bool(list(ok.get(keys.PLANNER_STATUS, payload=codec.encode({}), timeout=10)))


def sim_calls_refused(session: Any, what: list[str], timeout: float = 3.0) -> list[bool]:
    """Query each sim queryable of ``what`` (execute, reset, fk, state) at once; True for each that
    got no reply at all, not even an error (the router never lets the client's query reach them)."""
    msgs = {"execute": EXECUTE, "fk": {"q": [[0.3, -0.3, 0.2, 0.8, 0.3]]}, "reset": {}, "state": {}}
    pending = [session.get(keys.sim(0, w), payload=codec.encode(msgs[w]), timeout=timeout) for w in what]
    return [not list(h) for h in pending]


def impersonation_refused(cfg: Any, session: Any) -> bool:
    """A stranger (the client user) serves reach/planner/plan; True when a plan still gets the
    one reply, the real planner's."""
    with open_session(cfg, connect_timeout_ms=10000) as stranger:
        fake = stranger.declare_queryable(keys.PLANNER_PLAN, lambda q: q.reply(q.key_expr, b"impostor"))
        time.sleep(0.5)
        replies = list(session.get(keys.PLANNER_PLAN, payload=codec.encode(PLAN), timeout=30))
        fake.undeclare()
    return (len(replies) == 1 and replies[0].ok is not None
            and codec.decode_raw(replies[0].ok.payload.to_bytes())["neurons"].size > 0)


def announces_refused(cfg: Any, session: Any, n: int = 1) -> int:
    """A stranger publishes ``n`` forged model announcements; how many never reached a
    subscriber (and the planner kept its model)."""
    heard: list = []
    sub = session.declare_subscriber(keys.LEARNER_ANNOUNCE, lambda m: heard.append(m))
    before = call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"]
    with open_session(cfg, connect_timeout_ms=10000) as stranger:
        for i in range(n):
            stranger.put(keys.LEARNER_ANNOUNCE, codec.encode({"version": f"m-forged-{i}", "metrics": {}, "online": False}))
        time.sleep(1.0)
    sub.undeclare()
    return n - len(heard) if call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"] == before else 0


def plans(session: Any) -> bool:
    return call(session, keys.PLANNER_PLAN, PLAN, timeout=60)["neurons"].size > 0


def babbles(session: Any, seed: int, episodes: int = 8) -> dict[str, Any]:
    out = call(session, keys.BABBLER_RUN, {"episodes": episodes, "starts": 8, "seed": seed, "kind": "train"}, timeout=300)
    assert out["episodes"] == episodes, out
    return out


def learns(session: Any, dataset: str, timeout: float = 30.0) -> str:
    """Train on ``dataset``; wait until the planner serves the new model (the learner's
    announcement reached it); its version."""
    v = call(session, keys.LEARNER_TRAIN, {"dataset": dataset, "set": ["ae.max_updates=100"]}, timeout=300)["version"]
    deadline = time.monotonic() + timeout
    while call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"] != v:
        if time.monotonic() > deadline:
            raise TimeoutError(f"the planner never loaded {v}")
        time.sleep(0.2)
    return v

