"""`mimic play POLICY -o OUT.mp4 [--seconds 20]`: a video of the deterministic policy, with
the reference motion as a ghost on MimicLab's humanoids."""

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("play", help="render a trained policy to an MP4 (reference as a ghost)")
    p.add_argument("source", help="a shipped policy file, a training run directory or checkpoint")
    p.add_argument("-o", "--out", required=True, metavar="OUT.mp4")
    p.add_argument("--seconds", type=float, default=20.0, help="length of the video")
    p.add_argument("--seed", type=int, default=12345, help="seed of the first episode")
    p.add_argument("--size", type=int, nargs=2, default=(480, 480), metavar=("W", "H"))
    p.add_argument("--no-ghost", action="store_true", help="leave the reference out")
    p.set_defaults(func=_play)


def _play(args: argparse.Namespace) -> int:
    from mimic.cli import CommandError
    from mimic.cli.evaluate import load_for_cli
    from mimic.learn.evaluate import play_policy

    if not args.out.endswith(".mp4"):
        raise CommandError(f"-o must name an .mp4 file, got {args.out!r}")
    if not 0 < args.seconds <= 600:
        raise CommandError(f"--seconds must be in (0, 600], got {args.seconds}")
    if min(args.size) < 16 or max(args.size) > 4096:
        raise CommandError(f"--size must be within 16..4096 pixels, got {args.size}")
    cfg, policy, path = load_for_cli(args.source)
    record = play_policy(
        policy, cfg.env.id, cfg.env.kwargs.for_evaluation(), args.out, args.seconds, args.seed,
        cfg.env.action_scaling, not args.no_ghost, tuple(args.size),
    )  # fmt: skip
    lengths = ", ".join(str(n) for n in record["episode_lengths"])
    print(
        f"{args.out}: {record['seconds']:.1f} s of {path.name} on {cfg.env.id} "
        f"(episode steps: {lengths}); poster {record['poster']}"
    )
    return 0
