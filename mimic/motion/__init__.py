"""Motion clips in DeepMimic's format: loading, validation, sampling; BVH files read and
written (mimic.motion.bvh_import retargets one onto the humanoid: it loads MuJoCo for its
PD check, so it is imported where used, not here)."""

from mimic.motion.bvh import Bvh, BvhFormatError, read_bvh
from mimic.motion.clip import Motion, MotionFormatError, load_motion
from mimic.motion.library import motion_path, shipped_motions

__all__ = [
    "Bvh",
    "BvhFormatError",
    "Motion",
    "MotionFormatError",
    "load_motion",
    "motion_path",
    "read_bvh",
    "shipped_motions",
]
