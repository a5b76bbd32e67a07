"""Facts of the Meka-A2-like LEFT arm (docs/arm-facts.md, mirrored from the right arm).

Frames: the chest (robot) frame has x forward, y left, z up; at q = 0 the arm hangs straight
down. The left arm keeps Meka's joint axes and mirrors the J2 offset and the J1 limits
(docs/arm-facts.md: "the left arm has J2 at y = +0.03175 and the J1 limits mirrored").
All lengths in metres, angles in radians unless named ``*_deg``.
"""

from __future__ import annotations

import numpy as np

JOINTS = ("j0_shoulder_pitch", "j1_shoulder_roll", "j2_upper_arm_roll", "j3_elbow", "j4_forearm_roll",
          "j5_wrist_pitch", "j6_wrist_yaw")
N_ACTIVE = 5  # J0..J4 are commanded; the wrist J5, J6 is held at 0

# Joint axes (unit vectors in the parent frame, every origin has rpy = 0).
AXES = np.array([
    (0.0, -1.0, 0.0),
    (-1.0, 0.0, 0.0),
    (0.0, 0.0, -1.0),
    (0.0, -1.0, 0.0),
    (0.0, 0.0, -1.0),
    (0.0, -1.0, 0.0),
    (-1.0, 0.0, 0.0),
])

# Joint origins from the parent link (J0 from the chest frame).
ORIGINS = np.array([
    (0.0, 0.18465, 0.2337),   # left shoulder
    (0.0, 0.0, 0.0),
    (0.0, 0.03175, -0.27857),  # mirrored outward offset
    (0.00502, 0.0, 0.0),
    (0.0, 0.0, -0.27747),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0),
])

FOREARM = 4  # the row of ORIGINS that is the forearm: elbow J3 to wrist J4 (0.27747 m)


def origins(forearm_scale: float = 1.0) -> np.ndarray:
    """ORIGINS (7, 3) m with the forearm (row FOREARM) scaled by ``forearm_scale`` (robot.forearm_scale:
    a grown arm, E10); 1.0 gives ORIGINS exactly (the same floats, so the MJCF text is unchanged)."""
    o = ORIGINS.copy()
    o[FOREARM] = ORIGINS[FOREARM] * float(forearm_scale)
    return o


# Limits (deg): URDF / shipped ma12 ranges, J1 mirrored; J4 is the intersection of the
# A2R4 URDF range and the shipped ±110.6.
LIMITS_DEG = np.array([
    (-80.0, 200.0),
    (-150.0, 24.0),
    (-85.0, 85.0),
    (-0.28, 132.8),
    (-19.7, 110.6),
    (-58.83, 58.83),
    (-60.0, 60.0),
])
LIMITS = np.deg2rad(LIMITS_DEG)
VEL_LIMITS = np.deg2rad(np.array([30.0, 30.0, 50.0, 50.0, 150.0, 40.0, 40.0]))  # rad/s
EFFORT = np.array([40.0, 40.0, 20.0, 20.0, 4.0, 8.0, 8.0])  # Nm

# Hand site in the wrist frame (after J6): palm centre below the wrist centre, a little to the
# palm side so that the forearm roll J4 moves the hand too (the H2 palm frame is 0.044 m out
# and the finger base 0.1 m further; our site sits between them).
HAND_OFFSET = np.array([0.03, 0.0, -0.12])

# Link masses (kg) of the children of J0..J6 (docs/arm-facts.md, source [A]), and the hand payload on the wrist.
MASSES = np.array([2.031, 0.566, 2.296, 0.223, 1.468, 0.278, 0.093])
HAND_MASS = 0.838

# Head: camera frame above the neck, pitched down to look at the workspace in front of the
# left arm. Pose in the chest frame: position, and pitch about +y (down is positive).
HEAD_POS = np.array([0.06, 0.0, 0.40])
HEAD_PITCH = np.deg2rad(30.0)


def head_rotation() -> np.ndarray:
    """Rotation matrix (3, 3) from the head camera frame to the chest frame.

    Head frame: x along the optical axis (forward, pitched down), y left, z up-ish.
    """
    c, s = np.cos(HEAD_PITCH), np.sin(HEAD_PITCH)
    # rotation about +y by +pitch tips +x downwards (towards -z)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def chest_to_head(p: np.ndarray) -> np.ndarray:
    """Points (..., 3) in the chest frame -> the head camera frame."""
    return (np.asarray(p) - HEAD_POS) @ head_rotation()


def head_to_chest(p: np.ndarray) -> np.ndarray:
    """Points (..., 3) in the head camera frame -> the chest frame."""
    return np.asarray(p) @ head_rotation().T + HEAD_POS
