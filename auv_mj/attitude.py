"""Attitude of a free body in plain floats (compiled by the native engine as they are):
ZYX Euler angles to a quaternion, a rotation matrix to Euler angles, and the body-frame
velocity of a free joint."""

from __future__ import annotations

import math


def euler_to_quat(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of R = Rz(psi) Ry(theta) Rx(phi) (Fossen's ZYX)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def free_body_velocity(rot, qvel) -> tuple[float, float, float, float, float, float]:
    """nu = (u, v, w, p, q, r) of a free joint's body from its body-to-world rotation ``rot``
    (3 x 3, row-major, flat) and its qvel (MuJoCo's: the linear velocity in the world frame,
    the angular velocity in the body frame): (R^T qvel[:3], qvel[3:])."""
    v0, v1, v2 = qvel[0], qvel[1], qvel[2]
    return (
        rot[0] * v0 + rot[3] * v1 + rot[6] * v2,
        rot[1] * v0 + rot[4] * v1 + rot[7] * v2,
        rot[2] * v0 + rot[5] * v1 + rot[8] * v2,
        qvel[3], qvel[4], qvel[5],
    )  # fmt: skip


def rotation_to_euler(rot) -> tuple[float, float, float]:
    """(phi, theta, psi) of a body-to-NED rotation matrix (rows indexable), ZYX."""
    theta = -math.asin(min(max(rot[2][0], -1.0), 1.0))
    return math.atan2(rot[2][1], rot[2][2]), theta, math.atan2(rot[1][0], rot[0][0])
