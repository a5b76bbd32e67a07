"""The ``obstacles`` and ``margin`` fields of a request (sim execute, planner plan).

Wire form (chest frame, metres; shared/body/scene.py has the parser):

    obstacles: [{box: {centre: [x, y, z], half_size: [hx, hy, hz]}}
                | {sphere: {centre: [x, y, z], radius: r}}
                | {capsule: {from: [x, y, z], to: [x, y, z], radius: r}}, ...]
    margin: m, the clearance planning keeps (default scene.DEFAULT_MARGIN_M)

The field specs plug into ``codec.Schema``; errors are the scene parser's, naming the field
(``obstacles[1].sphere.radius``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from reach.shared.body.scene import DEFAULT_MARGIN_M, MAX_MARGIN_M, Obstacle, Scene, scene_from_obstacles
from reach.shared.wire import codec


@dataclass(frozen=True)
class Obstacles:
    """A list of wire obstacles -> a tuple of scene obstacles (Box, Sphere, Capsule)."""

    summary = "[{box | sphere | capsule}]"  # the keys table's cell (services/registry.py)

    def check(self, value: Any, where: str) -> tuple[Obstacle, ...]:
        return scene_from_obstacles(value, DEFAULT_MARGIN_M, field=where or "obstacles").obstacles


OBSTACLES = Obstacles()
MARGIN = codec.Scalar(float, lo=0.0, hi=MAX_MARGIN_M)


def scene_of(req: dict[str, Any]) -> Scene | None:
    """The scene of a checked request: None without ``obstacles`` (the field absent), else its
    obstacles (possibly none) with ``margin`` (m; default DEFAULT_MARGIN_M)."""
    if "obstacles" not in req:
        return None
    return Scene(obstacles=tuple(req["obstacles"]), margin=float(req.get("margin", DEFAULT_MARGIN_M)))


def wire(scene: Scene) -> dict[str, Any]:
    """The request fields of a scene: {obstacles: [...], margin: m}."""
    return scene.to_dict()
