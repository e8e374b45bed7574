"""`mimic milo run CONFIG.yaml --out DIR | --resume DIR`: the `milo` stage (mimic/offline)."""

import argparse

from mimic.cli.stage import add_stage_command


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("milo", help="run MILO inside a learned dynamics model")
    cmds = group.add_subparsers(dest="command", required=True)
    add_stage_command(cmds, "run", "milo", "run MILO inside a learned dynamics model")
    study = cmds.add_parser("study", help="run the stages of a study file one after another")
    study.add_argument("config", help="study YAML (configs/offline_*.yaml)")
    study.add_argument("--out", required=True, help="folder of the stages' run directories")
    study.set_defaults(func=_study)


def _study(args: argparse.Namespace) -> int:
    import json

    from mimic.cli import CommandError
    from mimic.cli.train import load_config_file
    from mimic.errors import ConfigError
    from mimic.jobs.study import run_study

    doc = load_config_file(args.config)
    try:
        result = run_study(doc, args.out, lambda name, kind: print(f"== {name} ({kind})"))
    except ConfigError as e:
        raise CommandError(f"{args.config}: {e}") from None
    print(json.dumps(result, indent=2, default=str))
    return 0 if "stopped_at" not in result else int(result["status"])
