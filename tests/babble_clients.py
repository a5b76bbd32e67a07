"""Concurrent babble clients (issue 15, load), shared by tests/service/test_babbler.py (8 clients
x 6 episodes) and benchmarks/campaign_babble_clients.py (8 clients x more).

``run_clients`` sends one babbling run per seed, each from its own thread, all at once, and times
each from its send to its reply (monotonic s). ``differs_from_alone`` compares a run's dataset with
the one a run of its seed makes alone in one process, array by array: an episode of another run in
it, one missing or one twice shows as a differing array.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reach.services.babbler.run import RunParams, run_local
from reach.services.common.store import DatasetStore
from reach.services.common.zenoh_io import call
from reach.shared.wire import keys


@dataclass
class ClientRun:
    seed: int
    sent: float  # monotonic s
    returned: float | None = None  # monotonic s; None: no reply
    reply: dict[str, Any] | None = None
    error: str | None = None

    @property
    def wall_s(self) -> float:
        """Send to reply (s): the time waiting behind other runs plus the run's own."""
        return (self.returned or float("nan")) - self.sent

    @property
    def waited_s(self) -> float:
        """Time before this run began babbling (s): wall minus the babbler's own run seconds."""
        return self.wall_s - self.reply["seconds"] if self.reply else float("nan")


def request(seed: int, episodes: int) -> dict[str, Any]:
    return {"episodes": episodes, "starts": 8, "seed": seed, "kind": "train"}


def run_clients(session: Any, seeds: list[int], episodes: int, timeout: float = 600.0) -> dict[int, ClientRun]:
    """One run per seed, each sent from its own thread at the same moment; wait for all."""
    go = threading.Event()
    out = {seed: ClientRun(seed, 0.0) for seed in seeds}

    def client(r: ClientRun) -> None:
        go.wait()
        r.sent = time.monotonic()
        try:
            r.reply = call(session, keys.BABBLER_RUN, request(r.seed, episodes), timeout=timeout)
        except Exception as e:  # counted, not raised: the caller reports every client
            r.error = f"{type(e).__name__}: {e}"
        r.returned = time.monotonic()

    threads = [threading.Thread(target=client, args=(out[s],), daemon=True) for s in seeds]
    for t in threads:
        t.start()
    go.set()
    for t in threads:
        t.join(timeout=timeout + 60)
    return out


def differs_from_alone(cfg: Any, home: Path, r: ClientRun, episodes: int, scratch: Path) -> list[str]:
    """The arrays of r's dataset that differ from a run of its seed alone in one process
    (stored under ``scratch``); [] when the datasets are equal."""
    got = DatasetStore(home, r.reply["dataset"]).load(verify=True)
    alone = DatasetStore(scratch, run_local(cfg, scratch, RunParams("train", episodes, 8, r.seed)).dataset).load()
    g = got.arrays()
    return [k for k, v in alone.arrays().items() if k not in g or not np.array_equal(g[k], v)]


def most_at_once(runs: list[ClientRun], slack_s: float = 0.05) -> int:
    """The most runs babbling at the same moment, from each run's interval [reply - its seconds,
    reply] on this machine's clock, each shrunk by ``slack_s`` at both ends (the reply's transit,
    not measured, would otherwise make back-to-back runs overlap); 1: one after another."""
    ev = sorted([(r.returned - r.reply["seconds"] + slack_s, 1) for r in runs]
                + [(r.returned - slack_s, -1) for r in runs],
                key=lambda e: (e[0], e[1]))
    n = best = 0
    for _, d in ev:
        n += d
        best = max(best, n)
    return best
