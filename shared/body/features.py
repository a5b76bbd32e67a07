"""The motor-sensory vector a(t) in A: one definition, every feature named with its range.

Layout (23 features), paper section III-A (A = M x S, S = proprioception x vision):
  motor          cmd_q_j0..j4, cmd_qd_j0..j4   commanded joint positions (rad), velocities (rad/s)
  proprioception q_j0..j4,     qd_j0..j4       measured joint positions (rad), velocities (rad/s)
  vision         hand_x, hand_y, hand_z        hand position in the head camera frame (m)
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


def assemble(cmd_q: np.ndarray, cmd_qd: np.ndarray, q: np.ndarray, qd: np.ndarray,
             hand_head: np.ndarray) -> np.ndarray:
    """Stack the parts (each (T, 5) or (T, 3)) into a(t) of shape (T, 23)."""
    return np.concatenate([cmd_q, cmd_qd, q, qd, hand_head], axis=-1)


def describe() -> list[dict]:
    """The layout as plain data (for `reach config --json` and clients)."""
    return [dict(index=i, name=f.name, group=f.group, unit=f.unit, lo=f.lo, hi=f.hi)
            for i, f in enumerate(FEATURES)]
