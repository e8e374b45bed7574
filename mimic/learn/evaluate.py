"""Evaluation: the deterministic (mean-action) policy for K episodes.

Per episode: return and length, and where the env reports them in `info` (MimicLab's
imitation envs do), the metrics of docs/deepmimic-reference.md §11 — the DTW cost between the
simulated and the reference joint positions, and the mean per-step pose error. On MimicLab's
humanoids also the field's tracking metrics, global MPJPE (mm) and success
(mimic/eval/tracking.py). Optionally the
first episode is rendered to an MP4 with a PNG poster (its frame at 1 s) beside it, and
on MimicLab's humanoids its first frames' joint positions, simulated and reference, can be
kept in the record ("trajectory": fps, parents, frames, reference) for the dashboard.
`play_policy` renders episodes one after another to an MP4 of a given length, MimicLab's
humanoids with their reference motion as a ghost.
"""

import json
import os
from pathlib import Path
from typing import Any

import imageio
import numpy as np
import torch

from mimic.atomic import write_atomic
from mimic.eval.tracking import frame_error, tracking_metrics
from mimic.learn.env_factory import ActionScaling, make_env
from mimic.learn.networks import GaussianPolicy
from mimic.learn.rollout import EPISODE_METRICS
from mimic.runs.rundir import RunDir


def _summary(values: list[float]) -> dict[str, float]:
    arr = np.asarray(values, dtype=np.float64)
    return {
        "mean": float(arr.mean()),
        "std": float(arr.std()),
        "min": float(arr.min()),
        "max": float(arr.max()),
    }


@torch.no_grad()
def evaluate_policy(
    policy: GaussianPolicy,
    env_id: str,
    kwargs: dict,
    episodes: int,
    seed: int,
    video: str | os.PathLike | None = None,
    video_seconds: float = 10.0,
    scaling: str = "box",
    trajectory_frames: int = 0,
) -> dict[str, Any]:
    render = {"render_mode": "rgb_array"} if video else {}
    env = make_env(env_id, kwargs, **render)
    action_map = ActionScaling.for_space(env.action_space, scaling)
    per_episode: list[dict[str, float]] = []
    writer = None
    humanoid = hasattr(env.unwrapped, "simulated_state")
    track = trajectory_frames > 0 and humanoid
    frames: dict[str, list] = {"frames": [], "reference": []}
    try:
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + ep)
            total, length, done = 0.0, 0, False
            info: dict[str, Any] = {}
            errors = [_joint_error(env.unwrapped)] if humanoid else []
            while not done:
                if track and ep == 0 and length < trajectory_frames:
                    _record_joints(env.unwrapped, frames)
                a = policy.mean_action(torch.as_tensor(obs, dtype=torch.float32)[None])[0]
                obs, reward, terminated, truncated, info = env.step(
                    action_map.to_env(a.numpy().astype(np.float64))
                )
                total += float(reward)
                length += 1
                done = terminated or truncated
                if humanoid:
                    errors.append(_joint_error(env.unwrapped))
                if video and ep == 0 and length <= video_seconds * _control_hz(env):
                    writer = _write_frame(writer, env, video)
                    if length == round(_control_hz(env)) or done:  # the frame at 1 s
                        imageio.imwrite(Path(video).with_suffix(".png"), writer.last)
            row = {"return": total, "length": float(length), "terminated": float(terminated)}
            row.update({k: float(info[k]) for k in EPISODE_METRICS if k in info})
            if humanoid:
                row.update(tracking_metrics(errors, bool(info.get("fallen", False))))
            per_episode.append(row)
    finally:
        if writer is not None:
            writer.close()
        env.close()
    keys = per_episode[0].keys()
    record: dict[str, Any] = {k: _summary([e[k] for e in per_episode]) for k in keys}
    record["episodes"] = per_episode
    record["num_episodes"] = episodes
    if video:
        record["video"] = str(video)
        record["poster"] = str(Path(video).with_suffix(".png"))
    if track:  # what the dashboard replays in 3D beside the reference
        skeleton = env.unwrapped.motion.skeleton
        record["trajectory"] = {
            "fps": _control_hz(env),
            "parents": [j.parent for j in skeleton.joints],
            **frames,
        }
    return record


def _joint_error(env) -> float:
    return float(frame_error(env.simulated_state().joint_pos, env.reference_state().joint_pos))


def _record_joints(env, frames: dict[str, list]) -> None:
    """The simulated and the reference joint positions now (clip frame, y up, mm)."""
    frames["frames"].append(np.round(env.simulated_state().joint_pos, 3).tolist())
    frames["reference"].append(np.round(env.reference_state().joint_pos, 3).tolist())


@torch.no_grad()
def play_policy(
    policy: GaussianPolicy,
    env_id: str,
    kwargs: dict,
    out: str | os.PathLike,
    seconds: float = 20.0,
    seed: int = 12345,
    scaling: str = "box",
    ghost: bool = True,
    size: tuple[int, int] = (480, 480),
) -> dict[str, Any]:
    """The deterministic policy for `seconds` of video (a new episode after each end) to an
    MP4 with a PNG poster of its frame at 1 s; the lengths of the episodes shown."""
    render: dict[str, Any] = {"render_mode": "rgb_array"}
    if env_id.startswith("mimic/"):  # MimicLab's humanoids draw the reference as a ghost
        render.update(render_ghost=ghost, render_width=size[0], render_height=size[1])
    env = make_env(env_id, kwargs, **render)
    action_map = ActionScaling.for_space(env.action_space, scaling)
    frames = max(1, round(seconds * _control_hz(env)))
    lengths: list[int] = []
    writer = None
    try:
        while writer is None or writer.frames < frames:
            obs, _ = env.reset(seed=seed + len(lengths))
            length, done = 0, False
            while not done and (writer is None or writer.frames < frames):
                a = policy.mean_action(torch.as_tensor(obs, dtype=torch.float32)[None])[0]
                obs, _, terminated, truncated, _ = env.step(
                    action_map.to_env(a.numpy().astype(np.float64))
                )
                length += 1
                done = terminated or truncated
                writer = _write_frame(writer, env, out)
                if writer.frames == min(round(_control_hz(env)), frames):  # the frame at 1 s
                    imageio.imwrite(Path(out).with_suffix(".png"), writer.last)
            lengths.append(length)
    finally:
        if writer is not None:
            writer.close()
        env.close()
    return {
        "video": str(out),
        "poster": str(Path(out).with_suffix(".png")),
        "frames": writer.frames,
        "seconds": writer.frames / _control_hz(env),
        "episode_lengths": lengths,
        "ghost": ghost and env_id.startswith("mimic/"),
    }


def _control_hz(env) -> float:
    fps = env.metadata.get("render_fps")
    return float(fps) if fps else 30.0


def _write_frame(writer, env, path):
    from mimic.render import Mp4Writer

    frame = env.render()
    if writer is None:
        h, w = frame.shape[:2]
        writer = Mp4Writer(path, w - w % 2, h - h % 2, fps=_control_hz(env))
    frame = frame[: writer.size[1], : writer.size[0]]
    writer.write(frame)
    writer.last = frame
    return writer


def write_eval_record(run_dir: RunDir, name: str, record: dict[str, Any]) -> Path:
    path = run_dir.writable(run_dir.eval_file(name))
    write_atomic(path, json.dumps(record, indent=2))
    return path
