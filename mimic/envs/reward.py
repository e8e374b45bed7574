"""Rewards as pure functions: DeepMimic's 5-term imitation reward and the heading task
reward (docs/deepmimic-reference.md §4, §12). AMP's style reward is the learner's
(mimic/learn/amp.py).

Imitation, simulated character 0 against reference 1 at the same time:
  r = Σ_k w_k·exp(−s_k·E_k) / Σ_k w_k, default w = pose 0.5, velocity 0.05,
  end_effector 0.15, root 0.2, com 0.1; scales s = 2, 0.1, 10, 5, 1 (= 10·0.1).
  E_pose = w_root·θ²(root rotation) + Σ_j w_j·θ²(local rotation j)
  E_vel  = w_root·|Δω_root|² + Σ_j w_j·|Δ(local angular velocity j)|²
  E_ee   = Σ_e |Δp̂_e|², p̂_e = H·(p_e − p_root) with its y replaced by p_e's height
  E_root = |Δp_root|² + 0.1·θ²(root) + 0.01·|Δv_root|² + 0.001·|Δω_root|²
  E_com  = |Δv_com|²
w_j = DiffWeight_j/ΣDiffWeight; θ = angle of the relative rotation; world frame velocities.
"""

import math
from collections.abc import Mapping

import numpy as np

from mimic.envs.character_state import CharacterState

IMITATION_WEIGHTS = {"pose": 0.5, "velocity": 0.05, "end_effector": 0.15, "root": 0.2, "com": 0.1}
IMITATION_SCALES = {"pose": 2.0, "velocity": 0.1, "end_effector": 10.0, "root": 5.0, "com": 1.0}


def check_weights(weights: Mapping[str, float] | None) -> dict[str, float]:
    """The imitation weights with `weights` overriding the defaults; unknown names and
    negative or all-zero weights are errors."""
    out = dict(IMITATION_WEIGHTS)
    for name, w in (weights or {}).items():
        if name not in out:
            raise ValueError(f"unknown reward weight {name!r}; known: {', '.join(out)}")
        if not np.isfinite(w) or w < 0:
            raise ValueError(f"reward weight {name!r} must be a finite number >= 0, got {w!r}")
        out[name] = float(w)
    if sum(out.values()) <= 0:
        raise ValueError("reward weights must not all be zero")
    return out


def rotation_angle_sq(r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """θ² of R0ᵀ·R1 for rotation matrices (..., 3, 3): cos θ = (tr(R0ᵀR1) − 1)/2."""
    cos = 0.5 * (np.einsum("...ij,...ij->...", r0, r1) - 1.0)
    return np.arccos(np.minimum(np.maximum(cos, -1.0), 1.0)) ** 2


def end_effector_features(state: CharacterState, end_effectors: np.ndarray) -> np.ndarray:
    """p̂_e (..., E, 3): joint origin relative to the root in the heading frame, y = height."""
    p = state.joint_pos[..., end_effectors, :]
    rel = (p - state.root_pos[..., None, :]) @ state.heading_t
    rel[..., 1] = p[..., 1]
    return rel


def imitation_errors(
    sim: CharacterState,
    ref: CharacterState,
    joint_weights: np.ndarray,
    end_effectors: np.ndarray,
) -> dict[str, float]:
    """The five error terms E_k of the imitation reward."""
    w_root, w = joint_weights[0], joint_weights[1:]
    root_sq = float(rotation_angle_sq(sim.root_rot, ref.root_rot))
    local_sq = rotation_angle_sq(sim.local_rot, ref.local_rot)
    d_root_w = sim.body_angvel[0] - ref.body_angvel[0]
    d_root_w_sq = float(d_root_w @ d_root_w)
    d_local = (sim.local_angvel - ref.local_angvel).ravel()
    d_ee = (
        end_effector_features(sim, end_effectors) - end_effector_features(ref, end_effectors)
    ).ravel()
    d_pos = sim.root_pos - ref.root_pos
    d_vel = sim.root_vel - ref.root_vel
    d_com = sim.com_vel - ref.com_vel
    return {
        "pose": float(w_root * root_sq + w @ local_sq),
        "velocity": float(w_root * d_root_w_sq + np.repeat(w, 3) @ (d_local * d_local)),
        "end_effector": float(d_ee @ d_ee),
        "root": float(d_pos @ d_pos + 0.1 * root_sq + 0.01 * (d_vel @ d_vel) + 0.001 * d_root_w_sq),
        "com": float(d_com @ d_com),
    }


def imitation_reward(
    errors: Mapping[str, float], weights: Mapping[str, float]
) -> tuple[float, dict[str, float]]:
    """(r, per-term rewards exp(−s_k·E_k))."""
    terms = {k: math.exp(-IMITATION_SCALES[k] * errors[k]) for k in IMITATION_SCALES}
    total = sum(weights[k] * terms[k] for k in terms) / sum(weights.values())
    return total, terms


def heading_task_reward(
    com_before: np.ndarray,
    com_after: np.ndarray,
    dt: float,
    target_heading: float,
    target_speed: float,
    scale: float = 0.25,
) -> float:
    """exp(−k·e²), e = max(0, v* − u), u = horizontal COM speed along the target direction;
    0 when the character does not move that way (u <= 0)."""
    direction = np.array([np.cos(target_heading), 0.0, -np.sin(target_heading)])
    u = float((np.asarray(com_after) - np.asarray(com_before)) @ direction) / dt
    if u <= 0.0:
        return 0.0
    e = max(0.0, target_speed - u)
    return float(np.exp(-scale * e * e))
