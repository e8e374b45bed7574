"""Motion clips in DeepMimic's format: loading, validation, sampling."""

from mimic.motion.clip import Motion, MotionFormatError, load_motion
from mimic.motion.library import motion_path, shipped_motions

__all__ = ["Motion", "MotionFormatError", "load_motion", "motion_path", "shipped_motions"]
