"""rerun logging, never required and never blocking.

A Recorder writes a recording file (``REACH_RERUN_DIR/<name>.rrd``) and, when
``REACH_RERUN_PROXY`` names a running proxy (``reach up`` supervises one on loopback, see
services/common/supervise.py), tees to it. ``RERUN=off`` or neither variable set: no recorder at
all (zero cost). A proxy that does not answer at start is left out (a gRPC sink to nothing blocks
5 s at connect and at exit); one that dies later drops the live stream, never the file.

Entities are named like paths:
    world/babble/start-<s>/ep-<i>   babbled hand paths (gray)
    world/target, world/hand/planned, world/hand/executed, world/hand/oracle
    world/map/beta                  map activity during planning, at the neurons' decoded hands
    world/map/path, world/map/start the fired neurons' hands, the start neuron's
    world/goal/region               the goal group's decoded hands
    world/obstacles/<i>             a plan's obstacles (boxes, spheres, capsules), when it has any
    world/map/inhibited             the inhibited neurons' decoded hands (obstacles)
    world/map/front                 the neurons each wave activated (the evaluator's recording)
    world/tests/..., world/scene/..., metrics/...   the evaluator's run recording, one entity per
                                    condition / method / kind: services/evaluator/recording.py

Planning (``Recorder.plan``) uses three sequence timelines: ``plan`` (the request, counted per
recorder, so several plans stay apart), ``plan_step`` (the wave / step within that plan) and
``plan_frame`` (frames counted across plans, for following a live stream).
"""

from __future__ import annotations

import importlib.util
import logging
import os
import socket
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import numpy as np

from reach.shared.env import Env
from reach.shared.learning.model import connected_rows

GRAY = (150, 150, 150, 120)
PROXY_PORT = 9876
# Beta frames per plan: at most PLAN_FRAMES (evenly spaced over the waves / steps), each at most
# PLAN_POINTS neurons, all together at most PLAN_BUDGET points (~20 bytes each in the recording).
# Environment: REACH_RERUN_PLAN_FRAMES (0: no beta frames), _PLAN_POINTS, _PLAN_BUDGET.
PLAN_FRAMES = 40
PLAN_POINTS = 20_000
PLAN_BUDGET = 200_000
# beta colours, low to high activity (blue, cyan, yellow, red)
_CMAP = np.array([[40, 60, 200], [40, 190, 220], [250, 220, 40], [230, 40, 30]], np.float64)

log = logging.getLogger("reach.viz")


def proxy_port() -> int:
    return PROXY_PORT if (port := Env.from_environ().rerun_port) is None else port


def proxy_url(port: int | None = None) -> str:
    return f"rerun+http://127.0.0.1:{port or proxy_port()}/proxy"


def rerun_binary() -> str | None:
    """The real rerun executable (rerun_cli/rerun in the rerun-sdk wheel), not the venv's Python
    wrapper in .venv/bin (killing that leaves the binary running). None when there is none."""
    p = Env.from_environ().rerun_cli_path
    if p and os.access(p, os.X_OK):
        return p
    try:
        spec = importlib.util.find_spec("rerun_cli")
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.submodule_search_locations:
        for d in spec.submodule_search_locations:
            exe = Path(d) / "rerun"
            if exe.is_file() and os.access(exe, os.X_OK):
                return str(exe)
    return None


def proxy_reachable(url: str, timeout: float = 0.3) -> bool:
    """Whether something listens at the proxy URL's host and port (a TCP connect)."""
    u = urlparse(url)
    try:
        with socket.create_connection((u.hostname or "127.0.0.1", u.port or PROXY_PORT), timeout=timeout):
            return True
    except OSError:
        return False


def colormap(v: np.ndarray) -> np.ndarray:
    """(n,) values in [0, 1] -> (n, 4) uint8 RGBA, blue (0) through red (1)."""
    return _LUT[np.round(np.clip(np.nan_to_num(np.asarray(v, np.float64)), 0, 1) * 255).astype(np.intp)]


def _lut() -> np.ndarray:
    x = np.linspace(0, len(_CMAP) - 1, 256)
    k = np.arange(len(_CMAP))
    rgb = np.stack([np.interp(x, k, _CMAP[:, c]) for c in range(3)], axis=1)
    return np.hstack([rgb, np.full((256, 1), 255.0)]).round().astype(np.uint8)


_LUT = _lut()


class Recorder:
    def __init__(self, name: str, path: Path | None = None, proxy: str | None = None):
        import rerun as rr
        self.rr = rr
        self.rec = rr.RecordingStream("reach", recording_id=name)
        sinks = []
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(path)))
        if proxy and not proxy_reachable(proxy):
            log.warning("rerun proxy %s does not answer: recording without the live stream", proxy)
            proxy = None
        if proxy:
            sinks.append(rr.GrpcSink(proxy))
        self.rec.set_sinks(*sinks)
        self.path, self.proxy = path, proxy
        self.n_plans, self.n_frames = 0, 0
        env = Env.from_environ()
        self.plan_frames = PLAN_FRAMES if env.rerun_plan_frames is None else env.rerun_plan_frames
        self.plan_points = PLAN_POINTS if env.rerun_plan_points is None else env.rerun_plan_points
        self.plan_budget = PLAN_BUDGET if env.rerun_plan_budget is None else env.rerun_plan_budget
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    @classmethod
    def from_env(cls, name: str) -> "Recorder | None":
        env = Env.from_environ()
        if env.rerun_off:
            return None
        d, proxy = env.rerun_dir, env.rerun_proxy
        if not d and not proxy:
            return None
        if not d and not proxy_reachable(proxy):
            log.warning("rerun proxy %s does not answer and REACH_RERUN_DIR is unset: not recording", proxy)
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

    # -- planning -------------------------------------------------------------------------------
    def _plan_time(self, plan: int, step: int) -> None:
        self.rec.set_time("plan", sequence=plan)
        self.rec.set_time("plan_step", sequence=int(step))
        self.rec.set_time("plan_frame", sequence=self.n_frames)
        self.n_frames += 1

    def plan(self, planner: Any, rp: Any, target: np.ndarray | None = None,
             executed: np.ndarray | None = None, scene: Any = None) -> int:
        """Log one plan (a shared.planner.ReachPlan from ``planner``, a ReachPlanner): the target,
        the goal region and the start, the map activity beta step by step (when it was planned
        with record=True), the chosen path, the executed hand path if given. Returns the plan's
        index on the ``plan`` timeline. The beta frames go in one columnar call (rr.log costs
        ~0.13 ms plus the conversion, a call per frame cost ~0.5 ms each)."""
        import pyarrow as pa
        rr, m = self.rr, planner.model
        k = self.n_plans
        self.n_plans += 1
        trace = rp.result.beta_trace if getattr(rp, "result", None) is not None else []
        n_points = min(self.plan_points, self.plan_budget // max(1, min(len(trace), self.plan_frames)))
        frames = _beta_frames(trace, m.connected, not str(rp.mode).startswith("faithful"), self.plan_frames,
                              n_points)

        def hands(neurons: np.ndarray) -> np.ndarray:  # decoded hands of connected neurons
            rows, ok = connected_rows(m.connected, np.atleast_1d(np.asarray(neurons, np.int64)))
            return np.asarray(m.hand[rows[ok]], np.float32)

        self._plan_time(k, frames[0][0] if frames else 0)
        if target is not None:
            self.rec.log("world/target", rr.Points3D([np.asarray(target, np.float32)], colors=[(255, 40, 40, 255)],
                                                     radii=[0.01]))
        self.rec.log("world/goal/region", rr.Points3D(hands(rp.goal_neurons), colors=[(255, 150, 40, 200)],
                                                      radii=0.004))
        self.rec.log("world/map/start", rr.Points3D(hands([rp.start_neuron]), colors=[(40, 220, 40, 255)], radii=0.008))
        if frames:
            rows = np.concatenate([f[1] for f in frames])
            lengths = [len(f[1]) for f in frames]
            n = len(frames)
            cols = rr.Points3D.columns(positions=np.asarray(m.hand[rows], np.float32),
                                       colors=colormap(np.concatenate([f[2] for f in frames]))).partition(lengths)
            radii = rr.Points3D.columns(radii=np.full(n, 0.003, np.float32))  # one per frame, splatted
            beta = np.concatenate([f[3] for f in frames]).clip(0, np.finfo(np.float32).max).astype(np.float32)
            beta = rr.AnyValues.columns(beta=pa.array(beta)).partition(lengths)
            self.rec.send_columns("world/map/beta", indexes=[
                rr.TimeColumn("plan", sequence=np.full(n, k)),
                rr.TimeColumn("plan_step", sequence=[f[0] for f in frames]),
                rr.TimeColumn("plan_frame", sequence=self.n_frames - 1 + np.arange(n))], columns=[*cols, *radii, *beta])
            self.n_frames += n - 1
        self._plan_time(k, frames[-1][0] if frames else int(rp.steps))
        self.rec.log("world/map/path", rr.Points3D(hands(rp.neurons), colors=[(255, 255, 255, 255)], radii=0.004))
        self.rec.log("world/hand/planned", rr.LineStrips3D([np.asarray(rp.predicted_hand, np.float32)],
                                                           colors=[(40, 160, 40, 255)], radii=[0.003]))
        if executed is not None:
            self.executed(executed, k)
        if scene:
            self.obstacles(scene, getattr(rp, "inhibited", None), m)
        return k

    def obstacles(self, scene: Any, inhibited: np.ndarray | None = None, model: Any = None) -> None:
        """A scene's obstacles (shared/body/scene.py) on the current plan, and the decoded hands of
        the neurons it inhibits (inhibited: (N,) bool; at most PLAN_POINTS of them, the same
        hash subsample as the beta frames)."""
        from reach.shared.body.scene import Box, Capsule, Sphere
        rr, red = self.rr, (230, 60, 60, 110)
        self.rec.log("world/obstacles", rr.Clear(recursive=True))
        for i, o in enumerate(scene.obstacles):
            path = f"world/obstacles/{i}"
            if isinstance(o, Box):
                self.rec.log(path, rr.Boxes3D(centers=[o.centre], half_sizes=[o.half_size], colors=[red],
                                              fill_mode="solid"))
            elif isinstance(o, Sphere):
                self.rec.log(path, rr.Ellipsoids3D(centers=[o.centre], half_sizes=[[o.radius] * 3], colors=[red],
                                                   fill_mode="solid"))
            elif isinstance(o, Capsule):
                a, b = np.asarray(o.start), np.asarray(o.end)
                self.rec.log(path, rr.LineStrips3D([np.stack([a, b]).astype(np.float32)], radii=[o.radius],
                                                   colors=[red]))
        if inhibited is not None and model is not None:
            rows, _ = sample_rows(model.connected, np.flatnonzero(inhibited), self.plan_points)
            self.rec.log("world/map/inhibited", rr.Points3D(np.asarray(model.hand[rows], np.float32),
                                                            colors=[(120, 20, 20, 200)], radii=0.003))

    def executed(self, hand: np.ndarray, plan: int | None = None) -> None:
        """The executed hand path (T, 3) of plan ``plan`` (default: the last one logged)."""
        self.rec.set_time("plan", sequence=self.n_plans - 1 if plan is None else plan)
        self.rec.log("world/hand/executed", self.rr.LineStrips3D([np.asarray(hand, np.float32)],
                                                                 colors=[(60, 90, 230, 255)], radii=[0.004]))

    def close(self) -> None:
        try:
            self.rec.flush(timeout_sec=5.0)
        except Exception as e:  # a severed live stream; the file is complete
            log.warning("rerun flush: %s", e)
        self.rec.disconnect()


def _beta_frames(trace: list, connected: np.ndarray, cumulative: bool, n_frames: int, n_points: int) -> list:
    """[(step, rows (k,) into model.connected / model.hand, colour value (k,) in [0, 1], beta (k,))]
    for at most n_frames of the trace's steps (evenly spaced, the first and the last), at most n_points each.

    cumulative (default mode): the trace holds the neurons each wave activated and beta stays
    once set, so a frame shows every neuron active by then, coloured by beta itself (the latency
    code: nearest the goal highest). Otherwise (faithful) each step holds the whole non-zero beta,
    coloured by log10 beta (it spans decades). One colour scale over the plan. Subsampling keeps
    the same neurons from frame to frame (a hash of the neuron index against a threshold)."""
    if not trace or n_frames <= 0:
        return []
    n = len(trace)
    picks = np.unique(np.linspace(0, n - 1, min(n, n_frames)).round().astype(int)).tolist()  # first and last
    out = []
    if cumulative:
        idx = np.concatenate([np.asarray(t[1], np.int64) for t in trace])
        beta = np.concatenate([np.asarray(t[2], np.float64) for t in trace])
        ends = np.cumsum([len(t[1]) for t in trace])
        rows, ok = connected_rows(connected, idx)
        ok &= np.isfinite(beta) & (beta > 0)
        if not ok.any():
            return []
        lo, hi = float(beta[ok].min()), float(beta[ok].max())
        count = np.cumsum(ok)
        key = _key(idx)
        for j in picks:
            e = int(ends[j])
            m = int(count[e - 1]) if e else 0
            if m == 0:
                continue
            mask = ok[:e] & (key[:e] < n_points / m) if m > n_points else ok[:e]
            sel = np.flatnonzero(mask)[:n_points]
            out.append((int(trace[j][0]), rows[sel], _unit(beta[sel], lo, hi), beta[sel]))
        return out
    frames = []
    for j in picks:
        idx, beta = np.asarray(trace[j][1], np.int64), np.asarray(trace[j][2], np.float64)
        rows, ok = connected_rows(connected, idx)
        ok &= np.isfinite(beta) & (beta > 0)  # explicit eq. 3 can diverge
        m = int(ok.sum())
        if m > n_points:
            ok &= _key(idx) < n_points / m
        sel = np.flatnonzero(ok)[:n_points]
        if sel.size:
            frames.append((int(trace[j][0]), rows[sel], beta[sel]))
    if not frames:
        return []
    lb = [np.log10(b) for _, _, b in frames]
    lo, hi = min(float(x.min()) for x in lb), max(float(x.max()) for x in lb)
    return [(s, r, _unit(x, lo, hi), b) for (s, r, b), x in zip(frames, lb)]


def sample_rows(connected: np.ndarray, neurons: np.ndarray, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows into model.connected / model.hand of at most about ``n_points`` of ``neurons`` (k,):
    the same hash subsample every time (a neuron shown once stays shown), connected ones only;
    and the mask over ``neurons`` of those kept."""
    neurons = np.asarray(neurons, np.int64)
    keep = np.ones(neurons.size, bool)
    if neurons.size > n_points:
        keep = _key(neurons) < n_points / neurons.size
    rows, ok = connected_rows(connected, neurons)
    keep &= ok
    return rows[keep], keep


def unit(v: np.ndarray) -> np.ndarray:
    """v scaled to [0, 1] over its own range (all ones when it has none)."""
    v = np.asarray(v, np.float64)
    return _unit(v, float(v.min()), float(v.max())) if v.size else v


def _key(idx: np.ndarray) -> np.ndarray:
    """A uniform value in [0, 1) per neuron index (Knuth's multiplicative hash)."""
    return ((idx.astype(np.uint64) * np.uint64(2654435761)) & np.uint64(0xFFFFFFFF)).astype(np.float64) / 2.0**32


def _unit(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (v - lo) / (hi - lo) if hi > lo else np.ones_like(v)
