"""Running an offline stage (mimic/offline) from the command line: CONFIG.yaml [--set ...]
-> a run directory like `mimic train` writes (docs/run-directory.md), through the job runner."""

import argparse
import json
import sys


def add_stage_command(group: argparse._SubParsersAction, name: str, kind: str, help: str) -> None:
    p = group.add_parser(name, help=help)
    p.add_argument("config", nargs="?", help=f"YAML config of a `{kind}` job (see configs/)")
    p.add_argument("--out", help="new run directory to write")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set epochs=20")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=lambda args: run_stage(kind, args))


def run_stage(kind: str, args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from mimic.cli.train import prepare_run
    from mimic.jobs.runner import run_job
    from mimic.runs.context import EXIT_OK, EXIT_STOPPED

    run_dir, _ = prepare_run(kind, args)
    bar = tqdm(unit="step", file=sys.stderr, disable=args.quiet)

    def on_step(step: int, row: dict[str, float]) -> None:
        bar.update(step + 1 - bar.n)
        shown = [k for k in ("train_loss", "val_loss", "ipm_return", "bc_nll", "eval_dtw_cost",
                             "eval_length", "checkpoint_dtw_cost") if k in row]  # fmt: skip
        bar.set_postfix({k: f"{row[k]:.4g}" for k in shown})

    try:
        status = run_job(run_dir.path, on_step=on_step)
    finally:
        bar.close()
    if status == EXIT_STOPPED:
        print(f"stopped; continue with: mimic {args.group} {args.command} --resume {run_dir.path}")
    if status != EXIT_OK:
        return status
    print(json.dumps(run_dir.read_result(), indent=2))
    print(f"run dir {run_dir.path}")
    return EXIT_OK
