"""`mimic motion inspect|render|check|import|export`: facts about a clip, its kinematic
playback as MP4, the open-loop PD-tracking check, a BVH file retargeted into a clip (with a
quality report), and a clip as BVH."""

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

    check = cmds.add_parser(
        "check", help="open-loop PD tracking: can the physics follow the clip without a policy?"
    )
    check.add_argument("file", help="clip file, or a shipped clip's name")
    check.add_argument("--episodes", type=int, default=2, help="reference-state starts (default 2)")
    check.add_argument("--seconds", type=float, default=3.0, help="horizon of each (default 3)")
    check.add_argument("--json", action="store_true", help="print JSON")
    check.set_defaults(func=_check)

    imp = cmds.add_parser("import", help="retarget a BVH file onto the humanoid as a clip")
    imp.add_argument("file", help="a .bvh file")
    imp.add_argument(
        "-o", "--out", required=True, help="output clip (.txt); the report goes beside"
    )
    imp.add_argument(
        "--skeleton",
        default="auto",
        help="joint map: cmu, mixamo, lafan1, humanoid, auto (by joint names) or a MAP.yaml",
    )
    imp.add_argument("--fps", type=float, default=30.0, help="frame rate of the clip (default 30)")
    imp.add_argument("--units", choices=["auto", "m", "cm", "mm", "in"], default="auto")
    imp.add_argument("--up", choices=["auto", "x", "y", "z"], default="auto", help="source up axis")
    imp.add_argument("--loop", choices=["auto", "wrap", "none"], default="auto")
    imp.add_argument(
        "--no-cleanup",
        action="store_true",
        help="keep the retargeted motion as it is: no grounding, contact pinning or lifting",
    )
    imp.add_argument(
        "--no-pd-check", action="store_true", help="skip the open-loop PD-tracking check (MuJoCo)"
    )
    imp.set_defaults(func=_import)

    export = cmds.add_parser("export", help="write a clip in another format")
    export.add_argument("file", help="clip file, or a shipped clip's name")
    export.add_argument("--format", choices=["bvh"], default="bvh")
    export.add_argument("-o", "--out", required=True, help="output file (.bvh)")
    export.set_defaults(func=_export)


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


def _open_loop_tracking(clip) -> dict:
    import mimic.envs  # noqa: F401  (registers the mimic/ ids)
    from mimic.envs.pd_tracking import open_loop_tracking

    return open_loop_tracking(clip)


def _check(args: argparse.Namespace) -> int:
    from mimic.cli import CommandError

    if not 1 <= args.episodes <= 1000:
        raise CommandError(f"--episodes must be between 1 and 1000, got {args.episodes}")
    if not 0.1 <= args.seconds <= 600:
        raise CommandError(f"--seconds must be between 0.1 and 600, got {args.seconds:g}")
    clip = _load(args.file).path
    import mimic.envs  # noqa: F401  (registers the mimic/ ids)
    from mimic.envs.pd_tracking import open_loop_tracking

    got = open_loop_tracking(clip, episodes=args.episodes, horizon=args.seconds)
    if args.json:
        print(json.dumps(got))
    else:
        print(
            f"{clip}: {got['time_to_fall_s']:.2f} s to fall (of {got['horizon_s']:g} s), fall "
            f"rate {got['fall_rate']:.2f}, pose error {got['pose_error_m']:.3f} m, DTW cost "
            f"{got['dtw_cost']:.1f}, over {got['episodes']} episodes"
        )
    return 0


def _import(args: argparse.Namespace) -> int:
    from mimic.cli import CommandError
    from mimic.motion.bvh_import import MAX_FPS, import_bvh, write_import

    if not 1.0 <= args.fps <= MAX_FPS:
        raise CommandError(f"--fps must be between 1 and {MAX_FPS:g}, got {args.fps:g}")
    try:
        got = import_bvh(
            args.file,
            skeleton=args.skeleton,
            fps=args.fps,
            units=args.units,
            up=args.up,
            loop=args.loop,
            cleanup=not args.no_cleanup,
            pd_check=None if args.no_pd_check else _open_loop_tracking,
        )
    except MotionFormatError as e:
        raise CommandError(str(e)) from None
    report, report_file = got.report, write_import(args.out, got.text, got.report)
    src, clip, err = report["source"], report["clip"], report["position_error_m"]
    skate, feet = report["feet"]["skate_cm_per_frame"], report["feet"]
    print(
        f"wrote {args.out} ({clip['frames']} frames, {clip['duration_s']} s, loop {clip['loop']})"
        f" and {report_file}"
    )
    print(
        f"source: {src['joints']} joints, map {src['skeleton_map']}, units {src['units']}, "
        f"up {src['up']}, scale {src['scale']}"
    )
    print(
        f"position error {err['mean']:.3f} m mean, {err['max']:.3f} m max; foot skate "
        f"{skate['mean']:.2f} cm/frame; penetration {feet['penetration_cm']} cm"
    )
    pd = report["pd_tracking"]
    if pd is not None:
        print(
            f"open-loop PD tracking: {pd['time_to_fall_s']:.2f} s to fall "
            f"(of {pd['horizon_s']} s), pose error {pd['pose_error_m']:.3f} m"
        )
    return 0


def _export(args: argparse.Namespace) -> int:
    from mimic.atomic import write_atomic
    from mimic.motion.bvh_export import clip_to_bvh

    motion = _load(args.file)
    write_atomic(args.out, clip_to_bvh(motion))
    print(f"wrote {args.out} ({motion.num_frames} frames of {motion.name}, humanoid3d skeleton)")
    return 0
