"""A spherical joint as three hinges about the joint's local x, then y, then z.

Rotation R = Rx(a)·Ry(b)·Rz(c) (MuJoCo applies a body's hinges in the order they are listed).
The decomposition is singular only at |b| = π/2, a twist of the limb about its own long axis
(body y for every limb of the humanoid), which the shipped clips stay far from (see
tests/mimic/test_character.py). Child-frame angular velocity ω = J(b, c)·(ȧ, ḃ, ċ).
"""

import numpy as np

from mimic import quat

_X, _Y, _Z = np.eye(3)


def quat_to_xyz(q: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with R(q) = Rx(a)·Ry(b)·Rz(c)."""
    r = quat.to_matrix(q)
    a = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    b = np.arctan2(r[..., 0, 2], np.hypot(r[..., 0, 0], r[..., 0, 1]))
    c = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    return np.stack([a, b, c], axis=-1)


def xyz_to_quat(angles: np.ndarray) -> np.ndarray:
    qa = quat.about_axis(_X, angles[..., 0])
    qb = quat.about_axis(_Y, angles[..., 1])
    qc = quat.about_axis(_Z, angles[..., 2])
    return quat.multiply(quat.multiply(qa, qb), qc)


def angvel_to_rates(angles: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Hinge rates (ȧ, ḃ, ċ) giving child-frame angular velocity omega."""
    b, c = angles[..., 1], angles[..., 2]
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    w0, w1, w2 = omega[..., 0], omega[..., 1], omega[..., 2]
    a_dot = (cc * w0 - sc * w1) / cb
    b_dot = sc * w0 + cc * w1
    c_dot = w2 - sb * a_dot
    return np.stack([a_dot, b_dot, c_dot], axis=-1)


def rates_to_angvel(angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
    b, c = angles[..., 1], angles[..., 2]
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    a_dot, b_dot, c_dot = rates[..., 0], rates[..., 1], rates[..., 2]
    return np.stack(
        [cb * cc * a_dot + sc * b_dot, -cb * sc * a_dot + cc * b_dot, sb * a_dot + c_dot], axis=-1
    )
