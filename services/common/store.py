"""Durable storage under the run folder: datasets of episodes and versioned models.

Every write is atomic (a temporary file in the same folder, fsync, os.replace), so a crash leaves
either the old or the new file, never half of one.

    <home>/data/<dataset>/episodes/ep-<id>.npz   one file per babbled episode (the durable record)
    <home>/data/<dataset>/dataset.npz            all episodes packed (fast loading), after a run
    <home>/data/<dataset>/manifest.json          parameters, episode ids and sha256 checksums
    <home>/models/<version>/{arrays.npz, manifest.json}
    <home>/models/CURRENT                        the version the planner should use
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from reach.shared.errors import BadRequest, StorageFull
from reach.shared.learning.dataset import Dataset
from reach.shared.learning.model import Model

EPISODE_FIELDS = ("samples", "hand", "start_id", "goal", "q_goal", "seed", "episode_id")
# stored where the sim reported them (episodes babbled before it did lack them): ae.vision = arm's
OPTIONAL_EPISODE_FIELDS = ("elbow_wrist",)


def _full(path: Path, e: OSError) -> StorageFull:
    """The clear error for a write that ran out of space (ENOSPC, EDQUOT)."""
    try:
        free = shutil.disk_usage(Path(path).parent if not Path(path).is_dir() else path).free
    except OSError:
        free = 0
    return StorageFull(f"no space left writing {path} ({free:,} bytes free): {e.strerror}; "
                       "nothing stored before was changed")


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync and rename:
    a reader sees the old file or the new one, never part of one. StorageFull when the disk is
    full (the old file, if any, stays as it was)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        if isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT):
            raise _full(path, e) from e
        raise


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class DatasetError(BadRequest):
    """A dataset name, its parameters or its stored files that do not fit."""

    code = "bad_dataset"


# --- datasets -------------------------------------------------------------------------------

def data_root(home: Path) -> Path:
    return Path(home) / "data"


class DatasetStore:
    """One dataset folder: episodes written one by one, then packed with a manifest."""

    def __init__(self, home: Path, name: str):
        if not name or "/" in name or name.startswith("."):
            raise DatasetError(f"bad dataset name {name!r}")
        self.name = name
        self.root = data_root(home) / name
        self.episodes_dir = self.root / "episodes"

    def episode_path(self, episode_id: int) -> Path:
        return self.episodes_dir / f"ep-{episode_id:06d}.npz"

    def write_episode(self, ep: dict[str, Any]) -> str:
        """Write one episode atomically; return its checksum."""
        names = EPISODE_FIELDS + tuple(k for k in OPTIONAL_EPISODE_FIELDS if k in ep)
        data = npz_bytes({k: np.asarray(ep[k]) for k in names})
        atomic_write(self.episode_path(int(ep["episode_id"])), data)
        return sha256(data)

    def done_ids(self) -> set[int]:
        """Ids of episodes already on disk and readable (a resumed run skips them). Read only:
        it never touches files, so it is safe while a run writes."""
        out = set()
        if not self.episodes_dir.exists():
            return out
        for p in self.episodes_dir.glob("ep-*.npz"):
            try:
                with np.load(p) as z:
                    if all(k in z for k in EPISODE_FIELDS):
                        out.add(int(z["episode_id"]))
            except Exception:
                continue
        return out

    def repair(self) -> int:
        """Before a (resumed) run: remove temporary files a crash left and unreadable episodes,
        so they are redone. Returns how many files were removed. Not for use during a run."""
        removed = 0
        if not self.episodes_dir.exists():
            return 0
        for p in self.episodes_dir.glob(".*.tmp"):
            p.unlink(missing_ok=True)
            removed += 1
        for p in self.episodes_dir.glob("ep-*.npz"):
            try:
                with np.load(p) as z:
                    ok = all(k in z for k in EPISODE_FIELDS)
            except Exception:
                ok = False
            if not ok:
                p.unlink(missing_ok=True)
                removed += 1
        return removed

    def write_params(self, params: dict[str, Any]) -> None:
        """Record the run's parameters before the first episode (a resume must match them)."""
        path = self.root / "params.json"
        if path.exists():
            old = json.loads(path.read_text())
            if old != params:
                raise DatasetError(f"dataset {self.name} exists with other parameters: {old} (asked: {params})")
            return
        atomic_write(path, json.dumps(params, indent=1, sort_keys=True).encode())

    def params(self) -> dict[str, Any]:
        return json.loads((self.root / "params.json").read_text())

    def pack(self, dt: float) -> dict[str, Any]:
        """Pack every episode (in id order) into dataset.npz and write the manifest."""
        ids = sorted(self.done_ids())
        parts, checks = [], {}
        for i in ids:
            p = self.episode_path(i)
            checks[p.name] = file_sha256(p)
            with np.load(p) as z:
                parts.append({k: z[k] for k in EPISODE_FIELDS + OPTIONAL_EPISODE_FIELDS if k in z})
        lens = [len(e["samples"]) for e in parts]
        arrays = dict(
            samples=np.concatenate([e["samples"] for e in parts]) if parts else np.zeros((0, 23)),
            hand=np.concatenate([e["hand"] for e in parts]) if parts else np.zeros((0, 3)),
            offsets=np.concatenate([[0], np.cumsum(lens)]).astype(np.int64),
            start_id=np.array([int(e["start_id"]) for e in parts], np.int32),
            goal=np.array([e["goal"] for e in parts]).reshape(-1, 3),
            q_goal=np.array([e["q_goal"] for e in parts]).reshape(-1, 5),
            seed=np.array([int(e["seed"]) for e in parts], np.int64),
            episode_id=np.array(ids, np.int64), dt=np.array(dt))
        if parts and all("elbow_wrist" in e for e in parts):
            arrays["elbow_wrist"] = np.concatenate([e["elbow_wrist"] for e in parts])
        data = npz_bytes(arrays)
        atomic_write(self.root / "dataset.npz", data)
        manifest = dict(name=self.name, created=time.strftime("%Y-%m-%dT%H:%M:%S"), n_episodes=len(ids),
                        n_samples=int(sum(lens)), dataset_sha256=sha256(data), params=self.params(),
                        episodes=checks)
        atomic_write(self.root / "manifest.json", json.dumps(manifest, indent=1).encode())
        return manifest

    def manifest(self) -> dict[str, Any]:
        return json.loads((self.root / "manifest.json").read_text())

    def load(self, verify: bool = False) -> Dataset:
        """The packed dataset (checksum-verified when ``verify``)."""
        path = self.root / "dataset.npz"
        if not path.exists():
            raise DatasetError(f"dataset {self.name} is not packed (incomplete run?) at {self.root}")
        if verify and file_sha256(path) != self.manifest()["dataset_sha256"]:
            raise DatasetError(f"dataset {self.name}: checksum mismatch")
        with np.load(path) as z:
            return Dataset.from_arrays({k: z[k] for k in z.files})

    def checksum(self) -> str:
        return self.manifest()["dataset_sha256"]


def list_datasets(home: Path, kind: str | None = None) -> list[str]:
    """Packed datasets, newest first; ``kind`` filters on params['kind'] (train | test)."""
    root = data_root(home)
    if not root.exists():
        return []
    found = []
    for d in root.iterdir():
        m = d / "manifest.json"
        if m.exists():
            params = json.loads(m.read_text()).get("params", {})
            if kind is None or params.get("kind") == kind:
                found.append((m.stat().st_mtime, d.name))
    return [n for _, n in sorted(found, reverse=True)]


# --- models ---------------------------------------------------------------------------------

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,199}")


def check_name(name: str, field: str) -> str:
    """``name`` if it is a plain dataset or model name (letters, digits, ``.``, ``_``, ``-``; no
    path separator, not hidden, at most 200 characters); else BadRequest naming ``field``. A
    request's name never leaves the data and model folders."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        shown = repr(name) if len(repr(name)) <= 80 else repr(name)[:80] + "..."
        raise BadRequest(f"{field}: {shown} is not a dataset or model name (letters, digits, '.', '_', '-')",
                         field=field)
    return name


def models_root(home: Path) -> Path:
    return Path(home) / "models"


def model_arrays(m: Model) -> dict[str, np.ndarray]:
    B = m.B.tocsr()
    out = dict(norm_lo=m.norm_lo, norm_hi=m.norm_hi, W=m.W, res=m.res, scale=np.array(m.scale),
               B_data=B.data, B_indices=B.indices, B_indptr=B.indptr, B_shape=np.array(B.shape),
               clock=np.array(m.clock), connected=m.connected, decoded=m.decoded, hand=m.hand)
    if m.body_error is not None:
        out["body_error"] = m.body_error
    if m.forward_body is not None:
        out["forward_body"] = m.forward_body
    if m.forward_state is not None:
        out.update({f"fm/{k}": v for k, v in m.forward_state.items()})
    for k, v in m.ae_state.items():
        out[f"ae/{k}"] = v
    return out


def save_model(home: Path, m: Model, make_current: bool = True) -> Path:
    """Write models/<version>/ atomically (a temporary folder renamed into place)."""
    root = models_root(home)
    root.mkdir(parents=True, exist_ok=True)
    final = root / m.version
    if final.exists():
        raise FileExistsError(f"model {m.version} already stored")
    tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{m.version}."))
    try:
        data = npz_bytes(model_arrays(m))
        (tmp / "arrays.npz").write_bytes(data)
        manifest = dict(version=m.version, config=m.config, dataset_checksum=m.dataset_checksum,
                        ae_arch=m.ae_arch, metrics=m.metrics, arrays_sha256=sha256(data),
                        n_neurons=m.n_neurons, n_synapses=m.n_synapses, n_connected=int(len(m.connected)),
                        created=time.strftime("%Y-%m-%dT%H:%M:%S"))
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1, default=_json_default))
        for f in tmp.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        os.rename(tmp, final)
    except BaseException as e:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT):
            raise _full(final, e) from e
        raise
    if make_current:
        atomic_write(root / "CURRENT", m.version.encode())
    return final


def partial_models(home: Path) -> list[Path]:
    """The temporary folders of model writes that never finished (a writer killed before its
    rename): ``models/.<version>.*``. Never a stored model: those are renamed into place whole."""
    root = models_root(home)
    return sorted(p for p in root.glob(".*") if p.is_dir()) if root.exists() else []


def remove_partial_models(home: Path) -> list[Path]:
    """Delete partial_models(home); only safe where no model is being written (the learner calls
    it as it starts: it is the one writer). Returns what it removed."""
    gone = partial_models(home)
    for p in gone:
        shutil.rmtree(p, ignore_errors=True)
    return gone


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o))


def current_version(home: Path) -> str | None:
    p = models_root(home) / "CURRENT"
    return p.read_text().strip() if p.exists() else None


def model_manifest(home: Path, version: str | None = None) -> dict[str, Any]:
    version = version or current_version(home)
    if version is None:
        raise FileNotFoundError("no model stored yet")
    return json.loads((models_root(home) / version / "manifest.json").read_text())


def load_model(home: Path, version: str | None = None) -> Model:
    """Load a stored model (default: CURRENT)."""
    version = version or current_version(home)
    if version is None:
        raise FileNotFoundError("no model stored yet: run `reach learn`")
    d = models_root(home) / version
    man = json.loads((d / "manifest.json").read_text())
    with np.load(d / "arrays.npz") as z:
        a = {k: z[k] for k in z.files}
    B = sp.csr_matrix((a["B_data"], a["B_indices"], a["B_indptr"]), shape=tuple(a["B_shape"]))
    ae_state = {k[3:]: v for k, v in a.items() if k.startswith("ae/")}
    fm_state = {k[3:]: v for k, v in a.items() if k.startswith("fm/")} or None
    return Model(version=man["version"], config=man["config"], dataset_checksum=man["dataset_checksum"],
                 norm_lo=a["norm_lo"], norm_hi=a["norm_hi"], ae_arch=man["ae_arch"], ae_state=ae_state,
                 W=a["W"], res=a["res"], scale=float(a["scale"]), B=B, clock=float(a["clock"]),
                 connected=a["connected"], decoded=a["decoded"], hand=a["hand"], metrics=man["metrics"],
                 body_error=a.get("body_error"), forward_state=fm_state, forward_body=a.get("forward_body"))
