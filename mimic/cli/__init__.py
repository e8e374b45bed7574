"""The `mimic` command line: one module per command group, each with a `register`."""

import argparse
import sys

from mimic.cli import (
    bc,
    dataset,
    dynamics,
    evaluate,
    job,
    milo,
    motion,
    play,
    policy,
    sweep,
    train,
)

COMMAND_GROUPS = [motion, job, train, evaluate, policy, play, dataset, dynamics, milo, bc, sweep]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mimic", description="MimicLab engine command line")
    sub = parser.add_subparsers(dest="group", required=True)
    for group in COMMAND_GROUPS:
        group.register(sub)
    return parser


class CommandError(Exception):
    """An error to print as one line and exit with status 2."""


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args) or 0
    except CommandError as e:
        print(f"mimic: error: {e}", file=sys.stderr)
        return 2
