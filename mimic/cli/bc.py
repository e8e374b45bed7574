"""`mimic bc run CONFIG.yaml --out DIR | --resume DIR`: the `bc` stage (mimic/offline)."""

import argparse

from mimic.cli.stage import add_stage_command


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("bc", help="behaviour cloning on a behaviour dataset")
    cmds = group.add_subparsers(dest="command", required=True)
    add_stage_command(cmds, "run", "bc", "behaviour cloning on a behaviour dataset")
