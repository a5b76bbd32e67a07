"""Forward kinematics of the left arm from the facts in ``shared.arm`` (independent of MuJoCo).

The chain: the chest frame, then for each joint i = 0..4 a translation by ``arm.ORIGINS[i]``
(expressed in the parent joint's frame, after the parent's rotation; every rpy is 0) and a
rotation by q_i about ``arm.AXES[i]``. The wrist J5, J6 is held at 0, so its origins simply add
to the hand offset. The hand site sits at ``arm.HAND_OFFSET`` in the last (wrist) frame.
Every function takes ``forearm_scale`` (robot.forearm_scale, default 1: the Meka's arm): the
forearm J3 -> J4 lengthened as the MJCF lengthens it (``arm.origins``), for a grown arm (E10).

Everything is in metres and radians, positions in the chest frame (x forward, y left, z up).
"""

from __future__ import annotations

import numpy as np

from reach.shared.body import arm

N_J = arm.N_ACTIVE
_AXES = arm.AXES[:N_J]
_ORIGINS = arm.ORIGINS[:N_J]
# J5, J6 at zero: the hand offset measured from the J4 frame.
_HAND_IN_J4 = arm.ORIGINS[N_J:].sum(axis=0) + arm.HAND_OFFSET
# Names of the rows returned by joint_positions().
POINT_NAMES = ("shoulder", "j2_upper_arm", "elbow", "wrist", "palm", "hand")


def rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation matrices (..., 3, 3) about the unit ``axis`` (3,) by ``angle`` (...) rad."""
    angle = np.asarray(angle, dtype=float)
    k = np.asarray(axis, dtype=float)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def _frames(q: np.ndarray, forearm_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins p (..., 5, 3) and frame rotations R (..., 5, 3, 3) after each joint's rotation."""
    q = np.asarray(q, dtype=float)
    origins = _ORIGINS if forearm_scale == 1.0 else arm.origins(forearm_scale)[:N_J]
    if q.shape[-1] != N_J:
        raise ValueError(f"q must have {N_J} joints in its last axis, got shape {q.shape}")
    lead = q.shape[:-1]
    p = np.empty(lead + (N_J, 3))
    R = np.empty(lead + (N_J, 3, 3))
    p_cur = np.zeros(lead + (3,))
    R_cur = np.broadcast_to(np.eye(3), lead + (3, 3))
    for i in range(N_J):
        # origin i is expressed in the frame of the parent joint (after its rotation)
        p_cur = p_cur + R_cur @ origins[i]
        R_cur = R_cur @ rotation(_AXES[i], q[..., i])
        p[..., i, :] = p_cur
        R[..., i, :, :] = R_cur
    return p, R


def fk_hand(q: np.ndarray, forearm_scale: float = 1.0) -> np.ndarray:
    """Hand site position (..., 3) in the chest frame, m, for joint angles q (..., 5), rad."""
    p, R = _frames(q, forearm_scale)
    return p[..., -1, :] + R[..., -1, :, :] @ _HAND_IN_J4


def joint_positions(q: np.ndarray, forearm_scale: float = 1.0) -> np.ndarray:
    """Points along the arm (..., 6, 3) for drawing, in the chest frame, m.

    Rows (``POINT_NAMES``): shoulder (J0 = J1 origin), J2 origin (upper arm, at elbow height),
    elbow (J3), wrist (J4 = J5 = J6 origin), palm (the hand offset's z part: the wrist-to-hand
    bend), hand site.
    """
    p, R = _frames(q, forearm_scale)
    wrist_R = R[..., -1, :, :]
    palm = p[..., -1, :] + wrist_R @ np.array([0.0, 0.0, _HAND_IN_J4[2]])
    hand = p[..., -1, :] + wrist_R @ _HAND_IN_J4
    # p rows: J0, J1 (= J0), J2, J3, J4; drop the duplicate J1.
    return np.concatenate([p[..., [0, 2, 3, 4], :], palm[..., None, :], hand[..., None, :]], axis=-2)


def world_axes(q: np.ndarray, forearm_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Joint axes (..., 5, 3) and joint origins (..., 5, 3) in the chest frame.

    Joint i rotates about its axis expressed in its parent's frame; the rotation about it leaves
    the axis unchanged, so R_after_i @ a_i equals R_parent @ a_i.
    """
    p, R = _frames(q, forearm_scale)
    axes = np.einsum("...ijk,ik->...ij", R, _AXES)
    return axes, p


def jacobian(q: np.ndarray, forearm_scale: float = 1.0) -> np.ndarray:
    """Positional Jacobian d p_hand / d q, (3, 5) for q (5,) or (..., 3, 5) for q (..., 5); m/rad."""
    axes, p = world_axes(q, forearm_scale)
    hand = fk_hand(q, forearm_scale)
    # revolute joint: column i = axis_i x (p_hand - p_i)
    cols = np.cross(axes, hand[..., None, :] - p)  # (..., 5, 3)
    return np.swapaxes(cols, -1, -2)


def fk_and_jacobian(q: np.ndarray, forearm_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Both at once (one pass of the chain): hand (..., 3) m and Jacobian (..., 3, 5) m/rad."""
    p, R = _frames(q, forearm_scale)
    hand = p[..., -1, :] + R[..., -1, :, :] @ _HAND_IN_J4
    axes = np.einsum("...ijk,ik->...ij", R, _AXES)
    cols = np.cross(axes, hand[..., None, :] - p)
    return hand, np.swapaxes(cols, -1, -2)
