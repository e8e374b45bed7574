"""`mimic dynamics fit CONFIG.yaml --out DIR | --resume DIR`: fit a dynamics ensemble."""

import argparse

from mimic.cli.stage import add_stage_command


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("dynamics", help="fit a dynamics ensemble on a behaviour dataset")
    cmds = group.add_subparsers(dest="command", required=True)
    add_stage_command(cmds, "fit", "dynamics", "fit a dynamics ensemble on a behaviour dataset")
