"""The motor-sensory vector a(t) in A: one definition, every feature named with its range.

Layout (23 features), paper section III-A (A = M x S, S = proprioception x vision):
  motor          cmd_q_j0..j4, cmd_qd_j0..j4   commanded joint positions (rad), velocities (rad/s)
  proprioception q_j0..j4,     qd_j0..j4       measured joint positions (rad), velocities (rad/s)
  vision         hand_x, hand_y, hand_z        hand position in the head camera frame (m)

With ``ae.vision = "arm"`` (a learning option, issue 13) six more vision features follow:
  vision         elbow_x..z, wrist_x..z         elbow (J3) and wrist (J4) in the head camera frame (m)
so that the map knows where the forearm is. The sim always reports them (``elbow_wrist``, (T, 6));
the learner appends them to a(t) only when asked, so the paper's 23-feature layout stays the default
and its indices (every slice below) are the same in both layouts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.body import arm

N_J = arm.N_ACTIVE
_J = [f"j{i}" for i in range(N_J)]
# Velocity ranges get some headroom over the limits: measured velocities overshoot a little.
_VEL_HEADROOM = 1.5


@dataclass(frozen=True)
class Feature:
    name: str
    group: str  # motor | proprioception | vision
    unit: str
    lo: float
    hi: float


def _build() -> tuple[Feature, ...]:
    lim, vel = arm.LIMITS[:N_J], arm.VEL_LIMITS[:N_J] * _VEL_HEADROOM
    out = []
    for prefix, group in (("cmd_", "motor"), ("", "proprioception")):
        out += [Feature(f"{prefix}q_{j}", group, "rad", float(lim[i, 0]), float(lim[i, 1])) for i, j in enumerate(_J)]
        out += [Feature(f"{prefix}qd_{j}", group, "rad/s", float(-vel[i]), float(vel[i])) for i, j in enumerate(_J)]
    out += [Feature(f"hand_{c}", "vision", "m", -1.5, 1.5) for c in "xyz"]
    return tuple(out)


FEATURES: tuple[Feature, ...] = _build()
NAMES: tuple[str, ...] = tuple(f.name for f in FEATURES)
DIM = len(FEATURES)  # 23

# Index groups into a(t).
CMD_Q = slice(0, N_J)
CMD_QD = slice(N_J, 2 * N_J)
MOTOR = slice(0, 2 * N_J)
Q = slice(2 * N_J, 3 * N_J)
QD = slice(3 * N_J, 4 * N_J)
PROPRIO = slice(2 * N_J, 4 * N_J)
VISION = slice(4 * N_J, 4 * N_J + 3)
LO = np.array([f.lo for f in FEATURES])
HI = np.array([f.hi for f in FEATURES])

# The arm layout's extra features (ae.vision = "arm"): elbow and wrist as the head camera sees them.
ARM_FEATURES: tuple[Feature, ...] = tuple(Feature(f"{p}_{c}", "vision", "m", -1.5, 1.5)
                                          for p in ("elbow", "wrist") for c in "xyz")
ELBOW = slice(DIM, DIM + 3)
WRIST = slice(DIM + 3, DIM + 6)
ARM_DIM = DIM + len(ARM_FEATURES)  # 29
VISIONS = ("hand", "arm")


def dim_of(vision: str) -> int:
    """The width of a(t) in a layout: 23 (``hand``, the paper's) or 29 (``arm``)."""
    if vision not in VISIONS:
        raise ValueError(f"vision must be one of {VISIONS}, got {vision!r}")
    return DIM if vision == "hand" else ARM_DIM


def vision_of(width: int) -> str:
    """The layout of states (..., width): ``hand`` for 23, ``arm`` for 29; ValueError otherwise."""
    if width == DIM:
        return "hand"
    if width == ARM_DIM:
        return "arm"
    raise ValueError(f"a motor-sensory state has {DIM} (vision hand) or {ARM_DIM} (vision arm) features, got {width}")


def assemble(cmd_q: np.ndarray, cmd_qd: np.ndarray, q: np.ndarray, qd: np.ndarray,
             hand_head: np.ndarray, elbow_wrist: np.ndarray | None = None) -> np.ndarray:
    """Stack the parts (each (T, 5) or (T, 3)) into a(t) of shape (T, 23); with ``elbow_wrist``
    (T, 6) m, head frame, the arm layout's (T, 29)."""
    parts = [cmd_q, cmd_qd, q, qd, hand_head] + ([] if elbow_wrist is None else [elbow_wrist])
    return np.concatenate(parts, axis=-1)


def describe(vision: str = "hand") -> list[dict]:
    """The layout as plain data (for `reach config --json` and clients)."""
    feats = FEATURES + (ARM_FEATURES if dim_of(vision) == ARM_DIM else ())
    return [dict(index=i, name=f.name, group=f.group, unit=f.unit, lo=f.lo, hi=f.hi)
            for i, f in enumerate(feats)]
