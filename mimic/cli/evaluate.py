"""`mimic eval RUN_DIR|CHECKPOINT|POLICY.pt --episodes K [--json] [--video OUT.mp4]`."""

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="evaluate a trained policy deterministically")
    p.add_argument("source", help="a training run directory, a checkpoint or a shipped policy")
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--json", action="store_true", help="print the evaluation record as JSON")
    p.add_argument("--video", metavar="OUT.mp4", help="render the first episode to an MP4")
    p.add_argument("--video-seconds", type=float, default=10.0)
    p.set_defaults(func=_eval)


def load_for_cli(source: str):
    """(TrainConfig, policy, path) of a run directory, checkpoint or shipped policy file, for
    a one-process command (one torch thread); a bad source is a one-line error."""
    import torch

    from mimic.cli import CommandError
    from mimic.learn.checkpoint import CheckpointError
    from mimic.learn.policy import load_policy

    torch.set_num_threads(1)
    try:
        return load_policy(source)
    except (FileNotFoundError, CheckpointError) as e:
        raise CommandError(str(e)) from None


def _eval(args: argparse.Namespace) -> int:
    from mimic.cli import CommandError
    from mimic.learn.evaluate import evaluate_policy

    if args.episodes < 1:
        raise CommandError(f"--episodes must be at least 1, got {args.episodes}")
    if args.video and not args.video.endswith(".mp4"):
        raise CommandError(f"--video must name an .mp4 file, got {args.video!r}")
    cfg, policy, path = load_for_cli(args.source)
    record = evaluate_policy(
        policy,
        cfg.env.id,
        cfg.env.kwargs.for_evaluation(),
        args.episodes,
        args.seed,
        args.video,
        args.video_seconds,
        cfg.env.action_scaling,
    )
    record["checkpoint"] = str(path)
    if args.json:
        print(json.dumps(record, indent=2))
        return 0
    print(f"{path} on {cfg.env.id}, {args.episodes} episodes (deterministic policy)")
    for key, stats in record.items():
        if isinstance(stats, dict):
            print(f"  {key:12} {stats['mean']:10.4f} ± {stats['std']:.4f}")
    if args.video:
        print(f"  video        {args.video}")
    return 0
