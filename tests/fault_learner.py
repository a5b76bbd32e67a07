"""The learner SIGKILLed while it writes a model (issue 15, faults), shared by
tests/service/test_learner_kill.py (3 kills) and benchmarks/campaign_learner_kill.py (10).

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
