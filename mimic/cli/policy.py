"""`mimic policy export RUN_DIR|CHECKPOINT -o policies/NAME.pt [--episodes 16]` and
`mimic policy reevaluate policies/NAME.pt [--episodes 16]`."""

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("policy", help="shipped policies: small files of a trained policy")
    cmds = p.add_subparsers(dest="command", required=True)
    e = cmds.add_parser(
        "export",
        help="write NAME.pt (policy network + observation normaliser) and its NAME.json sidecar",
    )
    e.add_argument("source", help="a training run directory or a checkpoint file")
    e.add_argument("-o", "--out", required=True, metavar="NAME.pt")
    e.add_argument(
        "--episodes",
        type=int,
        default=16,
        help="deterministic evaluation episodes recorded in the sidecar (0: none)",
    )
    e.add_argument("--seed", type=int, default=12345, help="seed of the first episode")
    e.set_defaults(func=_export)
    r = cmds.add_parser(
        "reevaluate", help="replace a shipped policy's sidecar evaluation with a fresh one"
    )
    r.add_argument("file", metavar="NAME.pt", help="a shipped policy file with its sidecar")
    r.add_argument("--episodes", type=int, default=16, help="deterministic episodes")
    r.add_argument("--seed", type=int, default=12345, help="seed of the first episode")
    r.set_defaults(func=_reevaluate)


def _export(args: argparse.Namespace) -> int:
    import torch

    from mimic.cli import CommandError
    from mimic.learn.checkpoint import CheckpointError
    from mimic.learn.shipped import export_policy

    if args.episodes < 0:
        raise CommandError(f"--episodes must be 0 or more, got {args.episodes}")
    if not args.out.endswith(".pt"):
        raise CommandError(f"-o must name a .pt file, got {args.out!r}")
    torch.set_num_threads(1)
    try:
        sidecar = export_policy(args.source, args.out, args.episodes, args.seed)
    except (FileNotFoundError, CheckpointError) as e:
        raise CommandError(str(e)) from None
    print(
        f"{args.out}: {sidecar['file_bytes'] / 1e6:.1f} MB, {sidecar['env']['id']}, "
        f"{sidecar['samples']} samples; sidecar {args.out[:-3]}.json"
    )
    _print_evaluation(sidecar)
    return 0


def _reevaluate(args: argparse.Namespace) -> int:
    import torch

    from mimic.cli import CommandError
    from mimic.learn.checkpoint import CheckpointError
    from mimic.learn.shipped import reevaluate

    if args.episodes < 1:
        raise CommandError(f"--episodes must be 1 or more, got {args.episodes}")
    torch.set_num_threads(1)
    try:
        sidecar = reevaluate(args.file, args.episodes, args.seed)
    except (FileNotFoundError, CheckpointError) as e:
        raise CommandError(str(e)) from None
    print(f"{Path(args.file).with_suffix('.json')}: evaluation replaced")
    _print_evaluation(sidecar)
    return 0


def _print_evaluation(sidecar: dict) -> None:
    ev = sidecar["evaluation"] or {}
    summary = {k: round(v["mean"], 4) for k, v in ev.items() if isinstance(v, dict)}
    if summary:
        print(f"evaluation over {ev['episodes']} episodes: {json.dumps(summary)}")
