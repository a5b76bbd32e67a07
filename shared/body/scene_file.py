"""The TOML scene file: its text -> a Scene (the services read the file; this only parses).

Format (chest frame, metres; the same keys as the wire's ``obstacles``):

    margin = 0.01            # optional, planning clearance (m)

    [[obstacles]]
    box = { centre = [0.35, 0.25, 0.08], half_size = [0.03, 0.03, 0.03] }

    [[obstacles]]
    sphere = { centre = [0.4, 0.1, 0.1], radius = 0.05 }

    [[obstacles]]
    capsule = { from = [0.3, 0.0, 0.0], to = [0.3, 0.0, 0.2], radius = 0.02 }
"""

from __future__ import annotations

import tomllib

from reach.shared.body.scene import Scene, scene_from_dict
from reach.shared.errors import BadRequest


def scene_from_toml(text: str) -> Scene:
    """Parse a TOML scene file's text; BadRequest for bad TOML or a bad field (named as on the wire)."""
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise BadRequest(f"scene file: not valid TOML ({e})", field="scene") from None
    return scene_from_dict(d)
