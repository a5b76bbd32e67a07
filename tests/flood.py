"""Floods of requests on a real sim (issue 15, the bounded queue and the size limit), shared by
tests/service/test_queue.py, tests/service/test_limits.py and benchmarks/campaign_queue.py.

``flood`` sends ``n`` large fk requests at once to a sim and sorts the replies: answered (the hand
checked), busy (with the retry hint), anything else; it reads the sim's peak resident memory
before and after. ``oversize`` sends requests over the sim's size limit one after another and
counts those refused with a clear error naming the payload.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reach.services.common.zenoh_io import call
from reach.shared.wire import codec, keys

Q0 = [0.3, -0.3, 0.2, 0.8, 0.3]


def vm_hwm_kb(pid: int) -> int:
    """Peak resident set size of ``pid`` (kB), from /proc/<pid>/status."""
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    raise AssertionError("no VmHWM")


@dataclass
class Flood:
    ok: int  # answered, the hand as a lone request's
    busy: int  # answered busy with retry_after_s
    other: list[str] = field(default_factory=list)  # anything else: what it was
    grown_mb: float = 0.0  # the sim's peak RSS after minus before (MiB)
    after_ok: bool = False  # a valid request answered correctly afterwards


def flood(session: Any, pid: int, sim: int = 0, n: int = 400, rows: int = 12_500, retry_s: float = 0.5) -> Flood:
    """``n`` fk requests of ``rows`` poses each (12,500 rows: 0.5 MB of float64) at once on sim
    ``sim`` (process ``pid``)."""
    q = np.tile(Q0, (rows, 1))
    want = call(session, keys.sim(sim, "fk"), {"q": q[:1]})["hand"][0]
    before = vm_hwm_kb(pid)
    payload = codec.encode({"q": q})
    pending = [session.get(keys.sim(sim, "fk"), payload=payload, timeout=120) for _ in range(n)]
    out = Flood(0, 0)
    for handler in pending:
        replies = list(handler)
        if not replies:
            out.other.append("no reply")
        elif replies[0].ok is not None:
            hand = codec.decode_raw(replies[0].ok.payload.to_bytes())["hand"][-1]
            if np.allclose(hand, want):
                out.ok += 1
            else:
                out.other.append(f"wrong hand {hand}")
        else:
            err = codec.decode_raw(replies[0].err.payload.to_bytes())["error"]
            if err["code"] == "busy" and err.get("retry_after_s") == retry_s:
                out.busy += 1
            else:
                out.other.append(f"{err['code']}: {err.get('message')}")
    out.grown_mb = (vm_hwm_kb(pid) - before) / 1024
    out.after_ok = bool(np.allclose(call(session, keys.sim(sim, "fk"), {"q": q[0]})["hand"][0], want))
    return out


@dataclass
class Oversize:
    sent: int
    refused: int  # bad_request naming the payload, its size and the limit
    other: list[str] = field(default_factory=list)
    after_ok: bool = False  # the sim's state answered afterwards


def oversize(session: Any, sim: int, limit: int, n: int = 1, rows: int = 120_000) -> Oversize:
    """``n`` execute requests of ``rows`` commands (120,000: 9.6 MB, past the 8 MiB default) one
    after another; each must be refused before it is decoded."""
    msg = {"cmd": np.zeros((rows, 10))}
    size = len(codec.encode(msg))
    out = Oversize(n, 0)
    for _ in range(n):
        try:
            call(session, keys.sim(sim, "execute"), msg, timeout=60)
            out.other.append("executed")
        except codec.RemoteError as e:
            if (e.code == "bad_request" and e.field == "payload" and f"{size} bytes" in e.message
                    and f"limit of {limit} bytes" in e.message):
                out.refused += 1
            else:
                out.other.append(f"{e.code}: {e.message}")
    out.after_ok = call(session, keys.sim(sim, "state"))["q"].shape == (5,)
    return out
