"""rerun logging, never required and never blocking.

A Recorder writes a recording file (``REACH_RERUN_DIR/<name>.rrd``) and, when
``REACH_RERUN_PROXY`` names a running proxy (``reach view`` starts one under supervisord),
tees to it. ``RERUN=off`` or neither variable set: no recorder at all (zero cost).

Entities are named like paths:
    world/babble/start-<s>/ep-<i>   babbled hand paths (gray)
    world/target, world/hand/planned, world/hand/executed, world/hand/oracle
    world/map/beta                  map activity during planning, at the neurons' decoded hands
    metrics/<name>                  scalars on the ``test`` timeline
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

GRAY = (150, 150, 150, 120)


class Recorder:
    def __init__(self, name: str, path: Path | None = None, proxy: str | None = None):
        import rerun as rr
        self.rr = rr
        self.rec = rr.RecordingStream("reach", recording_id=name)
        sinks = []
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(path)))
        if proxy:
            sinks.append(rr.GrpcSink(proxy))
        self.rec.set_sinks(*sinks)
        self.path = path
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    @classmethod
    def from_env(cls, name: str) -> "Recorder | None":
        if os.environ.get("RERUN", "").lower() == "off":
            return None
        d, proxy = os.environ.get("REACH_RERUN_DIR"), os.environ.get("REACH_RERUN_PROXY")
        if not d and not proxy:
            return None
        return cls(name, Path(d) / f"{name}.rrd" if d else None, proxy)

    def babble_episode(self, ep: dict[str, Any]) -> None:
        rr = self.rr
        self.rec.log(f"world/babble/start-{int(ep['start_id'])}/ep-{int(ep['episode_id'])}",
                     rr.LineStrips3D([np.asarray(ep["hand"], np.float32)], colors=[GRAY], radii=[0.002]))

    def path3d(self, entity: str, points: np.ndarray, color: tuple[int, ...], radius: float = 0.004) -> None:
        self.rec.log(entity, self.rr.LineStrips3D([np.asarray(points, np.float32)], colors=[color], radii=[radius]))

    def point(self, entity: str, p: np.ndarray, color: tuple[int, ...], radius: float = 0.01) -> None:
        self.rec.log(entity, self.rr.Points3D([np.asarray(p, np.float32)], colors=[color], radii=[radius]))

    def points(self, entity: str, p: np.ndarray, values: np.ndarray | None = None, radius: float = 0.003) -> None:
        colors = None
        if values is not None:
            v = np.clip(np.asarray(values, np.float64), 0, 1)
            colors = np.stack([255 * v, 80 + 0 * v, 255 * (1 - v), 0 * v + 255], axis=1).astype(np.uint8)
        self.rec.log(entity, self.rr.Points3D(np.asarray(p, np.float32), colors=colors, radii=radius))

    def scalar(self, entity: str, value: float) -> None:
        self.rec.log(entity, self.rr.Scalars(float(value)))

    def time(self, timeline: str, i: int) -> None:
        self.rec.set_time(timeline, sequence=int(i))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
