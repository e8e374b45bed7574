"""Quaternion and rotation helpers on numpy arrays.

Convention: quaternions are (w, x, y, z), the layout of DeepMimic clips and of MuJoCo's qpos.
Every function broadcasts over leading dimensions.
"""

import numpy as np

_EPS = 1e-12


def normalize(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def conjugate(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a·b (apply b first, then a)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def to_axis_angle(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis × angle, angle in [0, π]) of unit quaternions: the log map."""
    q = np.where(q[..., :1] < 0.0, -q, q)  # same rotation, shortest way round
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    # angle / sin(angle / 2) -> 2 as s -> 0
    scale = np.where(s > _EPS, angle / np.maximum(s, _EPS), 2.0)
    return q[..., 1:] * scale


def from_axis_angle(v: np.ndarray) -> np.ndarray:
    """Unit quaternion of rotation vectors v (..., 3): the exp map."""
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half) / angle -> 1/2 as angle -> 0
    k = np.where(angle > _EPS, np.sin(half) / np.maximum(angle, _EPS), 0.5)
    return np.concatenate([np.cos(half), v * k], axis=-1)


def angle(q: np.ndarray) -> np.ndarray:
    """Rotation angle in [0, π] of unit quaternions."""
    return np.linalg.norm(to_axis_angle(q), axis=-1)


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation along the shorter arc; t broadcasts as (..., 1)."""
    t = np.asarray(t, dtype=float)
    if t.ndim < q0.ndim:
        t = t[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6  # nearly parallel: lerp is exact to rounding
    safe = np.where(near, 1.0, sin_theta)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(near, t, np.sin(t * theta) / safe)
    return normalize(w0 * q0 + w1 * q1)


def about_axis(axis: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Quaternions of rotations by theta (...) about a fixed unit axis (3,)."""
    theta = np.asarray(theta, dtype=float)[..., None]
    return np.concatenate([np.cos(theta / 2), np.sin(theta / 2) * np.asarray(axis)], axis=-1)
