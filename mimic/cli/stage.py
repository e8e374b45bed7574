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
    from pydantic import ValidationError
    from tqdm import tqdm

    from mimic.cli import CommandError
    from mimic.cli.train import apply_overrides, load_config_file
    from mimic.jobs.context import EXIT_OK, EXIT_STOPPED
    from mimic.jobs.kinds import get_kind
    from mimic.jobs.rundir import RunDir
    from mimic.jobs.runner import run_job

    if bool(args.out) == bool(args.resume):
        raise CommandError("give exactly one of --out DIR (new run) or --resume DIR")
    if args.resume:
        run_dir = RunDir(args.resume)
        if not run_dir.job_file.exists():
            raise CommandError(f"{args.resume}: no job.yaml, not a run directory")
        found, doc = run_dir.read_job()
        if found != kind:
            raise CommandError(f"{args.resume}: a {found!r} job, not a {kind!r} one")
        if args.config:
            raise CommandError("--resume takes its config from the run; use --set to change it")
    else:
        if not args.config:
            raise CommandError("a CONFIG.yaml is needed for a new run")
        run_dir = RunDir(args.out)
        if run_dir.job_file.exists():
            raise CommandError(f"{args.out} already holds a run; use --resume {args.out}")
        doc = load_config_file(args.config)
    doc = apply_overrides(doc, args.set)
    try:
        cfg = get_kind(kind).config_model.model_validate(doc)
    except ValidationError as e:
        raise CommandError(f"invalid {kind} config:\n{e}") from None
    run_dir.write_job(kind, cfg.model_dump(mode="json"))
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
