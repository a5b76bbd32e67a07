"""The disk full while an episode or a model is written (issue 15, faults), shared by
tests/service/test_disk_full.py (one trial) and benchmarks/campaign_disk_full.py (several).

``small_disk`` mounts a small tmpfs to be the data home (``Unavailable`` with the reason where it
cannot: not root, no mount rights). ``trial`` is one round on running services (router, sim 0,
babbler, learner, planner on that home): fill the disk to ``leave`` bytes, ask for a babbling run
and a train, both of which must end with a clear ``disk_full`` error; check that nothing stored
before is damaged (every file's sha256 as before, CURRENT and the planner on the model before);
free the space; the same run resumes to completion and the train succeeds.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import fault_learner as F
from reach.services.babbler.run import RunParams
from reach.services.common import store
from reach.services.common.zenoh_io import call
from reach.shared.wire import codec, keys


class Unavailable(RuntimeError):
    """No tmpfs can be mounted here (the message says why)."""


@contextlib.contextmanager
def small_disk(mnt: Path, size_mb: int) -> Iterator[Path]:
    """A ``size_mb`` MiB tmpfs mounted on ``mnt`` (made), unmounted at the end."""
    mnt.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mb}m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise Unavailable(f"cannot mount a {size_mb} MiB tmpfs here: {r.stderr.strip() or r.returncode}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def fill(path: Path, leave: int) -> Path:
    """A filler file that leaves ``leave`` bytes free on path's file system; its path."""
    free = shutil.disk_usage(path).free
    with open(path / "filler", "wb") as f:
        f.write(b"\0" * max(0, free - leave))
    return path / "filler"


def checksums(home: Path) -> dict[str, str]:
    """sha256 of every file under ``home`` (by path relative to it)."""
    return {str(p.relative_to(home)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(home.rglob("*")) if p.is_file()}


def damaged(home: Path, before: dict[str, str]) -> list[str]:
    """The files of ``before`` now missing or changed."""
    now = checksums(home)
    return [k for k, v in before.items() if now.get(k) != v]


@dataclass
class Trial:
    leave: int  # bytes left free
    babble_error: codec.RemoteError | None  # the run's error (None: it did not fail)
    stored: int  # episodes of the run on disk when it failed
    torn_episodes: int  # of those, files that do not load
    train_error: codec.RemoteError | None
    checked: int  # files stored before the trial (their sha256 compared)
    damaged: list[str]  # of those, changed or gone after both failures
    current_kept: bool  # CURRENT and every stored model as before, no leftover temporary folder
    planner_model: str  # the model the planner answered with while the disk was full
    first: str | None  # CURRENT before the trial
    resumed: dict[str, Any]  # the run's reply once space was freed
    trained: str | None  # the train's version once space was freed

    def clear(self, e: codec.RemoteError | None, what: str) -> bool:
        """``e`` is the clear error: disk_full, "no space left", naming ``what``."""
        return e is not None and e.code == "disk_full" and "no space left" in e.message and what in e.message


def _error(fn: Any, *args: Any) -> codec.RemoteError | None:
    try:
        fn(*args)
    except codec.RemoteError as e:
        return e
    return None


def trial(session: Any, disk: Path, home: Path, run: dict, leave: int, timeout: float = 300.0) -> Trial:
    """One round (see the module's doc) with ``leave`` bytes free for the failed writes."""
    first, before = store.current_version(home), checksums(home)
    models = F.whole(home)
    filler = fill(disk, leave)
    try:
        b = _error(call, session, keys.BABBLER_RUN, run, timeout)
        eps = sorted((home / "data" / RunParams(**run).name() / "episodes").glob("ep-*.npz"))
        torn = 0
        for p in eps:  # each renamed into place whole, or not there
            try:
                with np.load(p) as z:
                    torn += not z.files
            except Exception:
                torn += 1
        t = _error(call, session, keys.LEARNER_TRAIN, F.TRAIN, timeout)
        bad = damaged(home, before)
        kept = store.current_version(home) == first and F.whole(home) == models and not store.partial_models(home)
        model = call(session, keys.PLANNER_PLAN, {"goal": {"target": [0.45, 0.35, 0.084]}}, timeout=30)["model"]
    finally:
        os.unlink(filler)  # space again
    out = call(session, keys.BABBLER_RUN, run, timeout)
    v = call(session, keys.LEARNER_TRAIN, {**F.TRAIN, "dataset": out["dataset"]}, timeout)["version"]
    return Trial(leave, b, len(eps), torn, t, len(before), bad, kept, model, first, out, v)
