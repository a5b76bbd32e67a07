"""A scene: static obstacles (boxes, spheres, capsules) around the arm, in the chest frame.

The wire form (a request's ``obstacles`` list; do not rename its keys, outside clients use them):

    obstacles: [{box: {centre: [x, y, z], half_size: [hx, hy, hz]}}
                | {sphere: {centre: [x, y, z], radius: r}}
                | {capsule: {from: [x, y, z], to: [x, y, z], radius: r}}, ...]

Units: metres, chest frame (x forward, y left, z up). ``Scene.margin`` (m) is the clearance that
planning keeps from every obstacle and that ``inside`` adds to them. Parsing raises BadRequest
naming the field (``obstacles[2].box.half_size``). Pure: no MuJoCo, no files
(``scene_file.scene_from_toml`` reads the text of a TOML scene file).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from reach.shared.errors import BadRequest

MAX_OBSTACLES = 64  # a request with more is refused (each adds geoms to check every step)
MAX_COORD_M = 10.0  # |coordinate| and size bound: far beyond the arm's reach (~0.7 m)
DEFAULT_MARGIN_M = 0.01  # planning clearance (the 1 cm of the classical baseline)
MAX_MARGIN_M = 0.2


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: centre (3,) m and half_size (3,) m (> 0)."""

    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]

    def to_dict(self) -> dict:
        return {"box": {"centre": list(self.centre), "half_size": list(self.half_size)}}

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (K,) m of points p (K, 3) to the surface: < 0 inside."""
        d = np.abs(p - np.asarray(self.centre)) - np.asarray(self.half_size)
        outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
        return outside + np.minimum(d.max(axis=-1), 0.0)


@dataclass(frozen=True)
class Sphere:
    """A sphere: centre (3,) m and radius m (> 0)."""

    centre: tuple[float, float, float]
    radius: float

    def to_dict(self) -> dict:
        return {"sphere": {"centre": list(self.centre), "radius": self.radius}}

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (K,) m of points p (K, 3) to the surface: < 0 inside."""
        return np.linalg.norm(p - np.asarray(self.centre), axis=-1) - self.radius


@dataclass(frozen=True)
class Capsule:
    """A capsule: the segment from -> to (3,) m each, swept by a ball of radius m (> 0).

    ``from`` is a Python keyword, so the field is ``start`` (wire: ``from``) and ``end`` (``to``).
    """

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float

    def to_dict(self) -> dict:
        return {"capsule": {"from": list(self.start), "to": list(self.end), "radius": self.radius}}

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (K,) m of points p (K, 3) to the surface: < 0 inside."""
        a, b = np.asarray(self.start), np.asarray(self.end)
        ab = b - a
        L2 = float(ab @ ab)
        s = np.zeros(len(p)) if L2 == 0.0 else np.clip((p - a) @ ab / L2, 0.0, 1.0)
        return np.linalg.norm(p - (a + s[:, None] * ab), axis=-1) - self.radius


Obstacle = Box | Sphere | Capsule


@dataclass(frozen=True)
class Scene:
    """Obstacles (a tuple, in request order) and the planning clearance margin (m).

    Hashable: a Sim keeps a model per scene (``Sim.set_scene``; compiled ones are cached by
    ``robot.shared_model``).
    """

    obstacles: tuple[Obstacle, ...] = ()
    margin: float = DEFAULT_MARGIN_M

    def __bool__(self) -> bool:
        return bool(self.obstacles)

    def to_dict(self) -> dict:
        """The wire form: {"obstacles": [...], "margin": m}."""
        return {"obstacles": [o.to_dict() for o in self.obstacles], "margin": self.margin}

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Smallest signed distance (K,) m of points (K, 3) to any obstacle (inf without any)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if not self.obstacles:
            return np.full(len(p), np.inf)
        return np.min([o.signed_distance(p) for o in self.obstacles], axis=0)

    def inside(self, points: np.ndarray, margin: float | None = None) -> np.ndarray:
        """(K,) bool: points (K, 3) m within ``margin`` (m; None: self.margin) of an obstacle, or in it."""
        m = self.margin if margin is None else float(margin)
        return self.signed_distance(points) < m

    def which(self, point: np.ndarray, margin: float | None = None) -> int | None:
        """Index of the first obstacle that ``point`` (3,) is inside (with margin), or None."""
        m = self.margin if margin is None else float(margin)
        p = np.asarray(point, dtype=float)[None]
        for i, o in enumerate(self.obstacles):
            if o.signed_distance(p)[0] < m:
                return i
        return None


EMPTY = Scene()


# ----------------------------------------------------------------------------- parsing

def _vec3(x: object, field: str) -> tuple[float, float, float]:
    if isinstance(x, (str, bytes)) or not isinstance(x, Sequence) and not isinstance(x, np.ndarray):
        raise BadRequest(f"{field}: must be a list of 3 numbers (m), got {type(x).__name__}", field=field)
    if len(x) != 3:
        raise BadRequest(f"{field}: must have 3 numbers (m), got {len(x)}", field=field)
    return tuple(_number(v, f"{field}[{i}]", field) for i, v in enumerate(x))  # type: ignore[return-value]


def _number(x: object, where: str, field: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise BadRequest(f"{where}: must be a number, got {type(x).__name__}", field=field)
    v = float(x)
    if not math.isfinite(v):
        raise BadRequest(f"{where}: must be finite, got {v}", field=field)
    if abs(v) > MAX_COORD_M:
        raise BadRequest(f"{where}: {v} is beyond +-{MAX_COORD_M} m", field=field)
    return v


def _positive(x: object, field: str) -> float:
    v = _number(x, field, field)
    if not v > 0.0:
        raise BadRequest(f"{field}: must be > 0 m, got {v}", field=field)
    return v


def _keys(d: Mapping, want: tuple[str, ...], field: str) -> None:
    missing = [k for k in want if k not in d]
    extra = sorted(str(k) for k in d if k not in want)
    if missing:
        raise BadRequest(f"{field}.{missing[0]}: missing (a {field.rsplit('.', 1)[-1]} has {', '.join(want)})",
                         field=f"{field}.{missing[0]}")
    if extra:
        raise BadRequest(f"{field}: unknown key {extra[0]!r} (expected {', '.join(want)})", field=f"{field}.{extra[0]}")


def obstacle_from_dict(d: object, field: str = "obstacles[0]") -> Obstacle:
    """One wire obstacle -> Box, Sphere or Capsule; BadRequest naming ``field`` and the key."""
    if not isinstance(d, Mapping) or len(d) != 1:
        raise BadRequest(f"{field}: must be one of {{box: ...}}, {{sphere: ...}}, {{capsule: ...}}", field=field)
    (kind, body), = d.items()
    f = f"{field}.{kind}"
    if kind not in ("box", "sphere", "capsule"):
        raise BadRequest(f"{field}: unknown obstacle kind {kind!r} (box, sphere or capsule)", field=field)
    if not isinstance(body, Mapping):
        raise BadRequest(f"{f}: must be a mapping, got {type(body).__name__}", field=f)
    if kind == "box":
        _keys(body, ("centre", "half_size"), f)
        hs = _vec3(body["half_size"], f"{f}.half_size")
        if min(hs) <= 0.0:
            raise BadRequest(f"{f}.half_size: every half size must be > 0 m, got {list(hs)}", field=f"{f}.half_size")
        return Box(centre=_vec3(body["centre"], f"{f}.centre"), half_size=hs)
    if kind == "sphere":
        _keys(body, ("centre", "radius"), f)
        return Sphere(centre=_vec3(body["centre"], f"{f}.centre"), radius=_positive(body["radius"], f"{f}.radius"))
    _keys(body, ("from", "to", "radius"), f)
    return Capsule(start=_vec3(body["from"], f"{f}.from"), end=_vec3(body["to"], f"{f}.to"),
                   radius=_positive(body["radius"], f"{f}.radius"))


def scene_from_obstacles(obstacles: object, margin: object = DEFAULT_MARGIN_M,
                         field: str = "obstacles") -> Scene:
    """A request's ``obstacles`` list (None or [] -> the empty scene) and margin (m) -> Scene."""
    if obstacles is None:
        obstacles = []
    if isinstance(obstacles, (str, bytes, Mapping)) or not isinstance(obstacles, Sequence):
        raise BadRequest(f"{field}: must be a list of obstacles, got {type(obstacles).__name__}", field=field)
    if len(obstacles) > MAX_OBSTACLES:
        raise BadRequest(f"{field}: {len(obstacles)} obstacles, at most {MAX_OBSTACLES}", field=field)
    m = _number(margin, "margin", "margin")
    if not 0.0 <= m <= MAX_MARGIN_M:
        raise BadRequest(f"margin: must be in [0, {MAX_MARGIN_M}] m, got {m}", field="margin")
    return Scene(obstacles=tuple(obstacle_from_dict(o, f"{field}[{i}]") for i, o in enumerate(obstacles)), margin=m)


def scene_from_dict(d: object) -> Scene:
    """The wire form {"obstacles": [...], "margin": m (optional)} -> Scene."""
    if not isinstance(d, Mapping):
        raise BadRequest(f"scene: must be a mapping with 'obstacles', got {type(d).__name__}", field="scene")
    extra = sorted(str(k) for k in d if k not in ("obstacles", "margin"))
    if extra:
        raise BadRequest(f"scene: unknown key {extra[0]!r} (expected obstacles, margin)", field=extra[0])
    return scene_from_obstacles(d.get("obstacles"), d.get("margin", DEFAULT_MARGIN_M))
