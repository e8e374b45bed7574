"""The field's tracking metrics (the PHC / ProtoMotions protocol), beside DeepMimic's.

Frame error: the mean over joints of the world distance between the character's joint and
the reference's (global, no alignment). Over an episode's frames (its start included):
- global MPJPE = the mean frame error, in mm;
- success = 0 if the frame error exceeds SUCCESS_LIMIT_M at any frame or the character
  falls, else 1; its mean over episodes is the success rate.
"""

import numpy as np

SUCCESS_LIMIT_M = 0.5


def frame_error(sim_joints: np.ndarray, ref_joints: np.ndarray) -> np.ndarray:
    """(..., J, 3) joint positions of character and reference -> (...) frame errors (m)."""
    return np.linalg.norm(np.asarray(sim_joints) - np.asarray(ref_joints), axis=-1).mean(-1)


def tracking_metrics(frame_errors, fell: bool) -> dict[str, float]:
    """`mpjpe_mm` and `success` of one episode from its per-frame errors (m)."""
    errors = np.asarray(frame_errors, dtype=np.float64)
    if errors.ndim != 1 or len(errors) == 0:
        raise ValueError(f"expected a non-empty 1-D series of frame errors, got {errors.shape}")
    return {
        "mpjpe_mm": 1000.0 * float(errors.mean()),
        "success": float(errors.max() <= SUCCESS_LIMIT_M and not fell),
    }
