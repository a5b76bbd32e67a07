"""The learner SIGKILLed while it writes a model (issue 15, faults), shared by
tests/service/test_learner_kill.py (3 kills) and benchmarks/campaign_learner_kill.py (10).

``cycle`` is one round of both: a kill (``kill_while_writing``), the checks, a new learner.
``kill_while_writing`` sends a train request, watches the models folder for the write's
temporary folder (models/.<version>.*, made just before the arrays are written and renamed into
place) and SIGKILLs the learner the moment it appears; a kill that came too late (the model
already renamed into place) counts as a miss. ``whole`` checks every stored model against its
manifest's checksum.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from reach.services.common import store
from reach.shared.wire import codec, keys

TRAIN = {"set": ["ae.max_updates=300"]}
PLAN = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": [0.3, -0.3, 0.2, 0.8, 0.3]}, "record": False}


@dataclass
class Kill:
    hit: bool  # killed while the write's temporary folder existed
    partial: list[str]  # temporary folders left behind
    current_before: str | None
    current_after: str | None


def kill_while_writing(session: Any, pid: int, home: Path, timeout: float = 300.0) -> Kill:
    root = store.models_root(home)
    before = store.current_version(home)
    pending = session.get(keys.LEARNER_TRAIN, payload=codec.encode(TRAIN), timeout=timeout)
    t0, hit = time.monotonic(), False
    while time.monotonic() - t0 < timeout:
        if any(e.name.startswith(".") and e.is_dir() for e in os.scandir(root)):
            os.kill(pid, signal.SIGKILL)
            hit = True
            break
        if store.current_version(home) != before:  # renamed into place before we saw it
            os.kill(pid, signal.SIGKILL)
            break
        time.sleep(0.0002)
    list(pending)  # the query ends: the router closes it once the learner is gone
    return Kill(hit, [p.name for p in store.partial_models(home)], before, store.current_version(home))


def whole(home: Path) -> list[str]:
    """Every stored model's version, each checked: its arrays' sha256 is the manifest's, and it
    loads. Raises AssertionError naming a torn one."""
    out = []
    for d in sorted(store.models_root(home).iterdir()):
        if d.name.startswith(".") or not d.is_dir():
            continue
        man = json.loads((d / "manifest.json").read_text())
        digest = hashlib.sha256((d / "arrays.npz").read_bytes()).hexdigest()
        assert digest == man["arrays_sha256"], f"model {d.name} is torn: arrays do not match the manifest"
        store.load_model(home, d.name)
        out.append(d.name)
    return out


@dataclass
class Cycle:
    kill: Kill
    torn: str | None  # what ``whole`` found torn, None: every stored model whole
    served: bool  # CURRENT, the planner's status and its plan all on a whole model
    cleared: bool  # the new learner removed the write's leftovers


def cycle(session: Any, procs: Any, home: Path, timeout: float = 120.0) -> Cycle:
    """Kill the learner of ``procs`` (conftest.Procs) mid-write, check the store and the planner,
    start a new learner as supervisord would and check it cleared the leftovers."""
    from reach.services.common.zenoh_io import call, wait_alive
    k = kill_while_writing(session, procs.procs["learner"].pid, home)
    procs.procs.pop("learner").wait(timeout=10)
    try:
        versions, torn = whole(home), None
    except AssertionError as e:
        versions, torn = [], str(e)
    served = (k.current_after in versions
              and call(session, keys.PLANNER_STATUS, {}, timeout=30)["model"] in versions
              and call(session, keys.PLANNER_PLAN, PLAN, timeout=30)["model"] in versions)
    procs.start("learner", "reach.services.learner")
    wait_alive(session, [("learner", "0")], timeout=timeout)
    return Cycle(k, torn, served, not store.partial_models(home))
