"""`mimic train CONFIG.yaml --out DIR [--resume DIR] [--set key=value ...]`.

Writes the same run directory a service worker writes (job.yaml + metrics, checkpoints,
eval records, result.json; docs/run-directory.md) and shows a progress bar.
"""

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a policy (PPO, TRPO/NPG, AMP, GAIL/GAIfO, BC)")
    p.add_argument("config", nargs="?", help="YAML training config (see configs/)")
    p.add_argument("--out", help="new run directory to write")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config value, e.g. --set iterations=50 --set algo.actor_lr=1e-4",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_train)


def apply_overrides(doc: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """key.sub=value pairs; values parse as YAML (numbers, booleans, lists)."""
    from mimic.cli import CommandError

    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise CommandError(f"--set expects KEY=VALUE, got {item!r}")
        node = doc
        parts = key.split(".")
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise CommandError(f"--set {key}: {part!r} is not a section")
            node = child
        node[parts[-1]] = yaml.safe_load(raw)
    return doc


def load_config_file(path: str) -> dict[str, Any]:
    from mimic.cli import CommandError

    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as e:
        raise CommandError(f"{path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise CommandError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(doc, dict):
        raise CommandError(f"{path}: expected a mapping of config sections")
    return doc


def prepare_run(kind: str, args: argparse.Namespace):
    """(RunDir, validated config) for `--out DIR CONFIG` (a new run) or `--resume DIR`, with
    `--set` applied; job.yaml written. Shared by `mimic train` and the offline stages."""
    from pydantic import ValidationError

    from mimic.cli import CommandError
    from mimic.jobs.kinds import get_kind
    from mimic.runs.rundir import RunDir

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
    return run_dir, cfg


def _train(args: argparse.Namespace) -> int:
    run_dir, cfg = prepare_run("train", args)
    return run_training(cfg, run_dir, quiet=args.quiet)


def run_training(cfg, run_dir, quiet: bool = False) -> int:
    """Run the prepared run directory through the job runner, with a progress bar."""
    from tqdm import tqdm

    from mimic.jobs.runner import run_job
    from mimic.runs.context import EXIT_OK, EXIT_STOPPED

    bar = tqdm(file=sys.stderr, disable=quiet)

    def on_step(step: int, row: dict[str, float]) -> None:
        # the run's progress.json: the limit nearest to ending it (iterations, s or samples)
        progress = json.loads((run_dir.path / "progress.json").read_text())
        bar.total, bar.unit, bar.n = progress["total"], f" {progress['unit']}", progress["done"]
        post = {"samples/s": f"{row.get('samples_per_s', 0):.0f}"}
        if "episode_return" in row:
            post["return"] = f"{row['episode_return']:.2f}"
        if "episode_length" in row:
            post["len"] = f"{row['episode_length']:.0f}"
        bar.set_postfix(post)

    try:
        status = run_job(run_dir.path, on_step=on_step)
    finally:
        bar.close()
    if status == EXIT_STOPPED:
        latest = run_dir.latest_checkpoint()
        print(f"stopped; checkpoint {latest}; continue with: mimic train --resume {run_dir.path}")
    if status != EXIT_OK:
        return status
    result = run_dir.read_result()
    ev = result.get("eval") or {}
    summary = ", ".join(f"{k} {v['mean']:.3f}" for k, v in ev.items() if isinstance(v, dict))
    print(
        f"done: {result['iterations']} iterations, {result['samples']} samples, "
        f"{result['wall_time_s']:.0f} s; eval {summary or '-'}; run dir {run_dir.path}"
    )
    return EXIT_OK
