"""Load on the planner (issue 15): many concurrent clients through the router, each sending
plan requests one after another; every answer is checked against the one the planner gave the
same request alone, latency per request, and the planner's resident memory sampled throughout.
Used by tests/service/test_load.py (short) and benchmarks/campaign_load.py (50 x 200)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reach.shared import config
from reach.shared.babbling import babble, task
from reach.shared.wire import codec, keys


def requests(cfg: config.Config, n: int) -> list[dict[str, Any]]:
    """n plan requests: targets spread over the task's arc, the eight starts in turn, no execute."""
    starts = babble.start_poses(cfg, 8)
    targets = task.arc_points(cfg, np.linspace(cfg.task.arc_deg_min, cfg.task.arc_deg_max, n))
    return [{"goal": {"target": targets[k].tolist()}, "start": {"joints": starts[k % 8].tolist()},
             "record": False} for k in range(n)]


def answer(reply: Any) -> tuple:
    """What must not change between a request served alone and under load (timings left out)."""
    if reply is None:
        return ("none",)
    if reply.ok is None:
        e = codec.decode_raw(reply.err.payload.to_bytes())["error"]
        return "error", e["code"], e.get("field")
    m = codec.decode_raw(reply.ok.payload.to_bytes())
    return m["reached"], m["reason"], m["neurons"].tolist(), m["commands"].tobytes()


def ask(session: Any, req: dict[str, Any], timeout: float) -> Any:
    replies = list(session.get(keys.PLANNER_PLAN, payload=codec.encode(req), timeout=timeout))
    return replies[0] if replies else None


def rss_kb(pid: int) -> int:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for {pid}")


@dataclass
class Load:
    """What a load run saw."""

    clients: int
    per_client: int
    latency_ms: list[float] = field(default_factory=list)
    wrong: int = 0  # answered, but not what the planner answers the request alone
    failed: int = 0  # no reply in time, or an error reply (busy counted apart)
    busy: int = 0  # busy replies (each retried after retry_after_s)
    seconds: float = 0.0
    rss_kb: list[tuple[int, int]] = field(default_factory=list)  # (plans done, planner RSS kB)

    @property
    def plans(self) -> int:
        return len(self.latency_ms)

    def rss_change(self, after: int) -> float:
        """Relative RSS change from the first sample with >= ``after`` plans done (the first
        sample in a run shorter than that) to the last."""
        base = [kb for n, kb in self.rss_kb if n >= after] or [self.rss_kb[0][1]]
        return (self.rss_kb[-1][1] - base[0]) / base[0]


def run(sessions: list[Any], reqs: list[dict[str, Any]], want: list[tuple], clients: int, per_client: int,
        planner_pid: int, timeout: float = 60.0) -> Load:
    """``clients`` threads (spread over ``sessions``), each sending ``per_client`` requests of
    ``reqs`` (client i starts at request i, then steps through them), checked against ``want``
    (the answers to reqs one by one)."""
    out = Load(clients, per_client)
    lock = threading.Lock()
    done = [0]
    stop = threading.Event()

    def client(i: int) -> None:
        s = sessions[i % len(sessions)]
        for j in range(per_client):
            k = (i + j * clients) % len(reqs)
            t0 = time.perf_counter()
            while True:
                r = ask(s, reqs[k], timeout)
                a = answer(r)
                if a[:2] == ("error", "busy"):
                    with lock:
                        out.busy += 1
                    time.sleep(codec.decode_raw(r.err.payload.to_bytes())["error"].get("retry_after_s", 0.5))
                    continue
                break
            ms = 1e3 * (time.perf_counter() - t0)
            with lock:
                out.latency_ms.append(ms)
                done[0] += 1
                if a[0] in ("none", "error"):
                    out.failed += 1
                elif a != want[k]:
                    out.wrong += 1

    def sample() -> None:
        while not stop.is_set():
            out.rss_kb.append((done[0], rss_kb(planner_pid)))
            stop.wait(0.5)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    t0 = time.perf_counter()
    threads = [threading.Thread(target=client, args=(i,), daemon=True) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    out.seconds = time.perf_counter() - t0
    stop.set()
    sampler.join(timeout=2)
    out.rss_kb.append((done[0], rss_kb(planner_pid)))
    return out
