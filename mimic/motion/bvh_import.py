"""BVH file -> humanoid3d clip and its quality report (`mimic motion import`).

read (bvh) -> map (skeleton_maps) -> retarget -> resample to the target rate (slerp) ->
feet on the ground, contacts pinned (ground_contact) -> loop detected -> report
(import_report, and the caller's physics check). Nothing is written until every step has
passed; then the clip and
`<clip>.report.json` are each written atomically.
"""

import json
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mimic import quat
from mimic.atomic import write_atomic
from mimic.characters.skeleton import Skeleton, load_skeleton
from mimic.motion import import_report
from mimic.motion.bvh import read_bvh
from mimic.motion.clip import Motion
from mimic.motion.ground_contact import clean_feet, foot_facts
from mimic.motion.retarget import retarget
from mimic.motion.skeleton_maps import choose_map, resolve

MAX_FPS = 1000.0
# A clip is cyclic when its last pose comes back to its first: the mean joint rotation
# between them under 25° and the root height within 3 cm (the shipped wrap clips: at most 23°
# and 0 cm; the acyclic ones: 30° and more, or 2 cm and more).
LOOP_MEAN_DEG = 25.0
LOOP_HEIGHT_M = 0.03


def report_path(clip_path: str | os.PathLike) -> Path:
    p = Path(clip_path)
    return p.with_name(f"{p.stem}.report.json")


def detect_loop(sk: Skeleton, poses: np.ndarray) -> tuple[str, float]:
    """("wrap" | "none", mean joint rotation in degrees between the last and first pose)."""
    a, b = poses[0], poses[-1]
    angles = []
    for j in sk.joints:
        o = j.pose_offset + (3 if j.type == "none" else 0)
        if j.type in ("none", "spherical"):
            angles.append(quat.angle(quat.multiply(quat.conjugate(a[o : o + 4]), b[o : o + 4])))
        elif j.type == "revolute":
            angles.append(abs(a[o] - b[o]))
    mean = float(np.degrees(np.mean(angles)))
    cyclic = mean < LOOP_MEAN_DEG and abs(a[1] - b[1]) < LOOP_HEIGHT_M
    return ("wrap" if cyclic else "none"), mean


def _resample(sk: Skeleton, poses: np.ndarray, frame_time: float, fps: float):
    """Frames spaced evenly over the source's duration at the rate nearest `fps`."""
    src_times = np.arange(len(poses)) * frame_time
    src = Motion(Path("source"), "none", src_times, poses, sk)
    count = max(2, round(src.duration * fps) + 1)
    times = np.linspace(0.0, src.duration, count)
    return src.duration / (count - 1), src.sample_pose(times)


def format_clip(loop: str, dt: float, poses: np.ndarray) -> str:
    rows = ",\n".join(json.dumps([dt, *map(float, p)]) for p in poses)
    return f'{{\n"Loop": "{loop}",\n"Frames":\n[\n{rows}\n]\n}}\n'


@dataclass(frozen=True, eq=False)
class Imported:
    text: str  # the clip file
    report: dict
    # humanoid joint -> (N, 3) its source joint at the BVH's frames, in the humanoid's y-up
    # frame and scale: enough to draw the source skeleton beside the clip
    source_positions: dict[str, np.ndarray]
    source_frame_time: float


def import_bvh(
    path: str | os.PathLike,
    skeleton: str = "auto",
    fps: float = 30.0,
    units: str = "auto",
    up: str = "auto",
    loop: str = "auto",
    cleanup: bool = True,
    pd_check: Callable[[Path], dict] | None = None,
) -> Imported:
    """The clip, its report and the source joints' positions (for a viewer). `pd_check`: a
    physics check of the clip file (the CLI passes mimic.envs.pd_tracking's; this layer does
    not load the envs). Raises BvhFormatError for a file or map it cannot use."""
    if not 1.0 <= fps <= MAX_FPS:
        raise ValueError(f"fps must be between 1 and {MAX_FPS:g}, got {fps!r}")
    sk = load_skeleton("humanoid3d")
    bvh = read_bvh(path)
    joint_map = choose_map(skeleton, bvh)
    chains = resolve(joint_map, bvh)
    moved = retarget(bvh, chains, sk, units, up)
    dt, poses = _resample(sk, moved.poses, bvh.frame_time, fps)
    before = foot_facts(sk, poses, dt)
    if cleanup:
        poses = clean_feet(sk, poses, dt)
    after = foot_facts(sk, poses, dt)
    detected, loop_deg = detect_loop(sk, poses)
    loop = detected if loop == "auto" else loop
    text = format_clip(loop, dt, poses)

    # the error at the source's own frames: the final clip sampled there
    final = Motion(Path("final"), "none", np.arange(len(poses)) * dt, poses, sk)
    at_source = final.sample_pose(
        np.minimum(np.arange(bvh.num_frames) * bvh.frame_time, final.duration)
    )
    report = {
        "source": {
            "file": str(bvh.path),
            "frames": bvh.num_frames,
            "frame_time_s": bvh.frame_time,
            "joints": len(bvh.joints),
            "skeleton_map": joint_map.name,
            "units": moved.units,
            "up": moved.up,
            "scale": round(moved.scale, 6),
        },
        "clip": {
            "frames": len(poses),
            "frame_time_s": dt,
            "duration_s": round(final.duration, 6),
            "loop": loop,
            "loop_detected": detected,
            "first_last_mean_rotation_deg": round(loop_deg, 3),
        },
        "position_error_m": import_report.position_error(sk, at_source, moved.source_positions),
        "feet_before_cleanup": import_report.foot_summary(before),
        "feet": import_report.foot_summary(after),
        "hinge_residual_deg": import_report.hinge_residual(moved.hinge_residual),
        "max_middle_hinge": import_report.middle_hinge(sk, poses),
        "pd_tracking": _checked(text, pd_check) if pd_check else None,
    }
    return Imported(text, report, moved.source_positions, bvh.frame_time)


def _checked(text: str, check: Callable[[Path], dict]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        clip = Path(tmp) / "humanoid3d_import.txt"
        clip.write_text(text)
        return check(clip)


def write_import(out: str | os.PathLike, text: str, report: dict) -> Path:
    """The clip at `out`, the report beside it; returns the report's path."""
    rp = report_path(out)
    report = {**report, "clip": {**report["clip"], "file": str(out)}}
    write_atomic(out, text)
    write_atomic(rp, json.dumps(report, indent=2) + "\n")
    return rp
