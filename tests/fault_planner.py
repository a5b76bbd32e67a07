"""The planner SIGKILLed mid-query under supervisord (issue 15, faults), shared by
tests/service/test_planner_kill.py (one kill) and benchmarks/campaign_kill.py (ten).

``kill_mid_query`` sends a burst of plan-and-execute requests, SIGKILLs the planner's process
while they are in flight, and waits for every reply channel to close: each request ends with a
reply (served before the kill), an error reply, or none (the router closes the queries of a
session that is gone); none may hang past the client's deadline. ``recover`` then waits until
supervisord has started a new planner and a plan is answered again.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from typing import Any

from reach.services.common import supervise
from reach.shared.wire import codec, keys

Q0 = [0.3, -0.3, 0.2, 0.8, 0.3]
PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": Q0}, "record": False}
DEADLINE_S = 20.0  # the clients' query timeout in the burst


@dataclass
class Kill:
    answered: int  # ok replies (served before the kill)
    errors: int  # error replies
    unanswered: int  # reply channels closed with no reply
    returned_s: float  # from the kill until the last channel closed, s
    old_pid: int


def planner_pid(home: Any) -> int:
    out = supervise.supervisorctl(home, "pid", "planner").stdout.strip()
    return int(out) if out.isdigit() else 0


def kill_mid_query(session: Any, home: Any, n: int = 24) -> Kill:
    pid = planner_pid(home)
    assert pid > 0, "no planner running"
    req = codec.encode({**PLAN, "execute": True})
    pending = [session.get(keys.PLANNER_PLAN, payload=req, timeout=DEADLINE_S) for _ in range(n)]
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    ok = err = none = 0
    for h in pending:
        replies = list(h)  # returns when the channel closes: a reply, the router's final, or the timeout
        if not replies:
            none += 1
        elif replies[0].ok is not None:
            ok += 1
        else:
            err += 1
    return Kill(ok, err, none, time.monotonic() - t0, pid)


def recover(session: Any, home: Any, old_pid: int, timeout: float = 60.0) -> tuple[float, dict]:
    """Seconds from now until a new planner (not ``old_pid``) answers a plan; the plan's reply."""
    from reach.services.common.zenoh_io import NoReply, call
    t0 = time.monotonic()
    while True:
        pid = planner_pid(home)
        if pid and pid != old_pid:
            try:
                return time.monotonic() - t0, call(session, keys.PLANNER_PLAN, PLAN, timeout=5.0)
            except NoReply:
                pass
        if time.monotonic() - t0 > timeout:
            raise TimeoutError(f"no new planner answered within {timeout:.0f} s")
        time.sleep(0.05)
