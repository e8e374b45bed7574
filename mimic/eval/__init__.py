"""Evaluation metrics in numpy (no MuJoCo, no torch): DTW cost and pose error
(docs/deepmimic-reference.md §11), global MPJPE and success (tracking.py)."""

from mimic.eval.dtw import cost_matrix, dtw_cost, frame_costs
from mimic.eval.pose_error import buffer_size, episode_metrics, pose_sample

__all__ = [
    "buffer_size",
    "cost_matrix",
    "dtw_cost",
    "episode_metrics",
    "frame_costs",
    "pose_sample",
]
