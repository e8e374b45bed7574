"""`mimic milo run CONFIG.yaml --out DIR | --resume DIR`: the `milo` stage (mimic/offline)."""

import argparse

from mimic.cli.stage import add_stage_command


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("milo", help="run MILO inside a learned dynamics model")
    cmds = group.add_subparsers(dest="command", required=True)
    add_stage_command(cmds, "run", "milo", "run MILO inside a learned dynamics model")
