"""The router killed and restarted (issue 15, faults), shared by
tests/service/test_router_restart.py (once during babbling, once during planning) and
benchmarks/campaign_router_restart.py (several times each).

``restart`` SIGKILLs the router, waits ``down_s``, starts a new one on the same port and says
when it accepts TCP connections. ``reconnected`` then opens a fresh session (it connects at once,
where an old one waits for its retry) and polls the liveliness tokens until every service holds
one again (a zenoh client session redeclares its token when it reconnects): seconds from the new
router's start, per service; a service back before that session's first poll shows that poll's
time. ``babble_through`` runs one babbling
run with restarts at given numbers of stored episodes; ``plan_through`` restarts the router while
a client keeps planning and checks the answers after it.
"""

from __future__ import annotations

import signal
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reach.services.babbler.run import RunParams
from reach.services.common.zenoh_io import NoReply, alive, call, open_session
from reach.shared.wire import codec, keys

PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": [0.3, -0.3, 0.2, 0.8, 0.3]}, "record": False}
SERVICES = [("sim", "0"), ("sim", "1"), ("babbler", "0"), ("planner", "0")]


def until_answers(session: Any, key: str, msg: dict, timeout: float = 60.0, per_call: float = 5.0) -> tuple[float, dict]:
    """Seconds until ``key`` answers ``msg`` (each try waits ``per_call`` s), and the reply."""
    t0 = time.monotonic()
    while True:
        try:
            return time.monotonic() - t0, call(session, key, msg, timeout=per_call)
        except (NoReply, codec.RemoteError):
            if time.monotonic() - t0 > timeout:
                raise
            time.sleep(0.2)


@dataclass
class Restart:
    at: float  # the new router's start (monotonic s)
    listening_s: float  # from its start until it accepts a TCP connection
    observer_s: float = float("nan")  # until a fresh session was open on it (reconnected)


def restart(procs: Any, down_s: float = 2.0, timeout: float = 60.0) -> Restart:
    """SIGKILL the router, start a new one on the same port ``down_s`` later."""
    procs.kill("router", signal.SIGKILL)
    time.sleep(down_s)
    t = time.monotonic()
    procs.start("router", "reach.services.router")
    while True:
        try:
            with socket.create_connection(("127.0.0.1", procs.port), timeout=0.5):
                return Restart(t, time.monotonic() - t)
        except OSError:
            if time.monotonic() - t > timeout:
                raise
            time.sleep(0.01)


def reconnected(cfg: Any, r: Restart, wanted: list[tuple[str, str]] = SERVICES,
                timeout: float = 120.0) -> dict[tuple[str, str], float]:
    """Seconds from the new router's start until each of ``wanted`` holds a liveliness token
    (sets ``r.observer_s``: when the fresh session could first look)."""
    seen: dict[tuple[str, str], float] = {}
    deadline = time.monotonic() + timeout
    with open_session(cfg, connect_timeout_ms=10000) as s:
        r.observer_s = time.monotonic() - r.at
        while len(seen) < len(wanted):
            if time.monotonic() > deadline:
                raise TimeoutError(f"not back {timeout:.0f} s after the router's restart: "
                                   f"{[w for w in wanted if w not in seen]}")
            up = alive(s, timeout=0.3)
            now = time.monotonic()
            for w in wanted:
                if w in up and w not in seen:
                    seen[w] = now - r.at
            time.sleep(0.02)
    return seen


def _quiet(fn: Any, *args: Any) -> None:
    try:
        fn(*args)
    except Exception:  # the query dies with the router; the run itself goes on
        pass


@dataclass
class Babble:
    stored_at: list[int]  # episodes on disk when each restart came
    restarts: list[Restart]
    reconnect_s: list[dict[tuple[str, str], float]]  # per restart, per service
    out: dict[str, Any]  # the completed run's reply


def stored(home: Path, run: dict) -> int:
    """Episodes of ``run`` on disk (each is renamed into place whole)."""
    name = RunParams(run["kind"], run["episodes"], run["starts"], run["seed"]).name()
    return len(list((home / "data" / name / "episodes").glob("ep-*.npz")))


def babble_through(procs: Any, cfg: Any, session: Any, home: Path, run: dict, at: list[int], down_s: float = 2.0,
                   wanted: list[tuple[str, str]] = SERVICES) -> Babble:
    """One run of ``run`` with a router restart each time ``at[k]`` episodes are on disk (the
    first request's reply dies with the router; the run goes on); then the same request until it
    answers with the whole run (it returns the stored dataset, or resumes the run)."""
    started = threading.Event()
    sub = session.declare_subscriber(keys.BABBLER_PROGRESS, lambda _: started.set())
    threading.Thread(target=_quiet, args=(call, session, keys.BABBLER_RUN, run, 900), daemon=True).start()
    if not started.wait(60):
        raise RuntimeError("the run did not start")
    res = Babble([], [], [], {})
    for n in at:
        deadline = time.monotonic() + 600
        while stored(home, run) < n:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{n} episodes never stored")
            time.sleep(0.01)
        res.stored_at.append(stored(home, run))
        r = restart(procs, down_s)
        res.restarts.append(r)
        res.reconnect_s.append(reconnected(cfg, r, wanted))
    # the babbler's one worker answers it once the run going on is over (or resumes a run that failed)
    _, out = until_answers(session, keys.BABBLER_RUN, run, timeout=900, per_call=900)
    deadline = time.monotonic() + 300
    while out["episodes"] < run["episodes"] and time.monotonic() < deadline:
        time.sleep(1)
        out = call(session, keys.BABBLER_RUN, run, timeout=900)
    sub.undeclare()
    res.out = out
    return res


@dataclass
class Plan:
    restart: Restart
    reconnect_s: dict[tuple[str, str], float]
    answered_s: float  # from the new router's start until the planning client's session had a plan
    # the planning client's outcomes, restart included: ok (the plan before), wrong, error, no reply
    in_flight: dict[str, int] = field(default_factory=dict)
    correct_after: int = 0  # of ``checks`` plans after it, equal to the plan before


def plan_through(procs: Any, cfg: Any, session: Any, want: list[int], down_s: float = 2.0, checks: int = 10,
                 wanted: list[tuple[str, str]] = SERVICES) -> Plan:
    """A client plans without pause; the router restarts under it; then ``checks`` plans are
    compared with ``want`` (the plan's neurons before)."""
    stop, counts = threading.Event(), {"ok": 0, "wrong": 0, "error": 0, "no reply": 0}

    def planning() -> None:
        while not stop.is_set():
            try:
                same = call(session, keys.PLANNER_PLAN, PLAN, timeout=5)["neurons"].tolist() == want
                counts["ok" if same else "wrong"] += 1
            except codec.RemoteError:
                counts["error"] += 1
            except NoReply:
                counts["no reply"] += 1
                time.sleep(0.1)
    th = threading.Thread(target=planning, daemon=True)
    th.start()
    try:
        deadline = time.monotonic() + 60
        while counts["ok"] < 3:  # planning goes on when the router goes
            if time.monotonic() > deadline:
                raise TimeoutError(f"no plans before the restart: {counts}")
            time.sleep(0.01)
        r = restart(procs, down_s)
        back = reconnected(cfg, r, wanted)
        until_answers(session, keys.PLANNER_PLAN, PLAN, timeout=120)
        answered = time.monotonic() - r.at
    finally:
        stop.set()
        th.join(timeout=30)
    good = sum(call(session, keys.PLANNER_PLAN, PLAN, timeout=30)["neurons"].tolist() == want for _ in range(checks))
    return Plan(r, back, answered, dict(counts), good)
