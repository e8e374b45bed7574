"""Pose samples and the episode pose metrics of DeepMimic's AMP test mode
(docs/deepmimic-reference.md §11).

A pose sample (15 × 3) of a character at one control step: entry 0 = (0, root height, 0),
entries 1..14 = joint origins minus the root position (world frame, no heading rotation).
Frame cost = mean over the 15 entries of the Euclidean distance between two samples.
"""

import math

import numpy as np

from mimic.eval.dtw import dtw_cost, frame_costs

MISSING_STEP_COST = 1.0


def pose_sample(joint_pos: np.ndarray) -> np.ndarray:
    """(..., J, 3) joint origins (y up) -> (..., J, 3) pose samples."""
    joint_pos = np.asarray(joint_pos, dtype=float)
    out = joint_pos - joint_pos[..., :1, :]
    out[..., 0, :] = 0.0
    out[..., 0, 1] = joint_pos[..., 0, 1]
    return out


def buffer_size(horizon_s: float, control_hz: float = 30.0) -> int:
    """Samples DeepMimic's DTW buffer holds for an episode: ceil(rate·horizon) + 2."""
    return math.ceil(control_hz * horizon_s - 1e-9) + 2


def episode_metrics(sim: np.ndarray, ref: np.ndarray, size: int) -> dict[str, float]:
    """`dtw_cost`: DTW cost of the simulated against the reference samples plus 1 for each
    sample short of `size` (the framework's test return, lower is better); `pose_error`:
    the time-aligned mean frame cost (no warping)."""
    sim, ref = np.asarray(sim, dtype=float), np.asarray(ref, dtype=float)
    if sim.shape != ref.shape or sim.ndim != 3 or len(sim) == 0:
        raise ValueError(
            "expected two equal (N, J, 3) sample arrays with N >= 1, "
            f"got {sim.shape} and {ref.shape}"
        )
    missing = max(0, size - len(sim))
    return {
        "dtw_cost": dtw_cost(sim, ref) + MISSING_STEP_COST * missing,
        "pose_error": float(np.mean(frame_costs(sim, ref))),
    }
