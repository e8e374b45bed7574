"""`mimic motion inspect|render`: facts about a clip, and its kinematic playback as MP4."""

import argparse
import json
import sys

import numpy as np
from tqdm import tqdm

from mimic.motion import Motion, MotionFormatError, load_motion, motion_path


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("motion", help="inspect and render motion clips")
    cmds = group.add_subparsers(dest="command", required=True)

    inspect = cmds.add_parser("inspect", help="print a clip's facts")
    inspect.add_argument("file", help="clip file, or a shipped clip's name (walk, spinkick...)")
    inspect.add_argument("--json", action="store_true", help="print JSON")
    inspect.set_defaults(func=_inspect)

    render = cmds.add_parser("render", help="play a clip kinematically into an MP4")
    render.add_argument("file", help="clip file, or a shipped clip's name")
    render.add_argument("-o", "--out", required=True, help="output .mp4 path")
    render.add_argument(
        "--seconds", type=float, default=None, help="length of the video (default: one clip length)"
    )
    render.add_argument("--size", default="480x480", help="WxH, even numbers (default 480x480)")
    render.add_argument("--fps", type=float, default=30.0)
    render.add_argument("--shadows", action="store_true", help="shadows (~4x slower on CPU)")
    render.add_argument("--reflections", action="store_true", help="floor reflections")
    render.set_defaults(func=_render)


def _load(name: str) -> Motion:
    from mimic.cli import CommandError

    try:
        return load_motion(motion_path(name))
    except (FileNotFoundError, MotionFormatError) as e:
        raise CommandError(str(e)) from None


def motion_facts(m: Motion) -> dict:
    durations = np.diff(m.frame_times)
    root_y = m.poses[:, 1]
    return {
        "file": str(m.path),
        "name": m.name,
        "loop": m.loop,
        "frames": m.num_frames,
        "duration_s": round(m.duration, 6),
        "frame_durations_s": sorted({round(float(d), 6) for d in durations}),
        "root_height_m": {
            "min": round(float(root_y.min()), 4),
            "max": round(float(root_y.max()), 4),
        },
        "cycle_offset_m": [round(float(v), 4) for v in m.cycle_offset] if m.is_cyclic else None,
    }


def _inspect(args: argparse.Namespace) -> int:
    facts = motion_facts(_load(args.file))
    if args.json:
        print(json.dumps(facts, indent=2))
        return 0
    for key, value in facts.items():
        if value is not None:
            print(f"{key:18} {value}")
    return 0


def _parse_size(text: str) -> tuple[int, int]:
    from mimic.cli import CommandError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CommandError(f"--size must look like 480x480, got {text!r}") from None
    return w, h


def _render(args: argparse.Namespace) -> int:
    from mimic.cli import CommandError
    from mimic.render import RenderSettings, render_motion

    motion = _load(args.file)
    width, height = _parse_size(args.size)
    if args.seconds is not None and not args.seconds > 0:
        raise CommandError(f"--seconds must be positive, got {args.seconds}")
    if not str(args.out).endswith(".mp4"):
        raise CommandError(f"--out must name an .mp4 file, got {args.out!r}")
    try:
        settings = RenderSettings(
            width=width, height=height, shadows=args.shadows, reflections=args.reflections
        )
    except ValueError as e:
        raise CommandError(str(e)) from None
    with tqdm(total=None, unit="frame", desc=f"render {motion.name}", file=sys.stderr) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        result = render_motion(
            motion, args.out, args.seconds, settings, fps=args.fps, progress=progress
        )
    print(
        f"wrote {result['path']} ({result['frames']} frames, {result['width']}x"
        f"{result['height']}, {result['bytes'] / 1024:.0f} KiB)"
    )
    return 0
