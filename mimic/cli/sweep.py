"""`mimic sweep run FILE.yaml --out DIR`: run a sweep file here, without the service
(docs/sweeps.md); `mimic sweep check FILE.yaml`: validate it and print its first points."""

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("sweep", help="search a job's config space (sweeps)")
    cmds = group.add_subparsers(dest="command", required=True)
    run = cmds.add_parser("run", help="run every trial of FILE here (budget.concurrency at once)")
    run.add_argument("file")
    run.add_argument("--out", required=True, help="directory for the trials' run directories")
    run.set_defaults(func=_run)
    check = cmds.add_parser("check", help="validate FILE against the job kind's schema")
    check.add_argument("file")
    check.set_defaults(func=_check)


def load_spec(path: str):
    """The sweep file as a SweepSpec, every point of its space checked against the kind."""
    from pydantic import ValidationError

    from mimic.cli import CommandError
    from mimic.cli.train import load_config_file
    from mimic.jobs.kinds import get_kind
    from mimic.sweeps.spec import SweepSpec, check_points

    doc = load_config_file(path)
    try:
        spec = SweepSpec.model_validate(doc)
        kind = get_kind(spec.base.kind)
        check_points(spec, kind.config_model, spec.base.config)
    except KeyError as e:
        raise CommandError(f"{path}: base.kind: {e.args[0]}") from None
    except ValidationError as e:
        errors = "; ".join(
            f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in e.errors()
        )
        raise CommandError(f"{path}: {errors}") from None
    return spec


def _check(args: argparse.Namespace) -> int:
    from mimic.sweeps.planner import next_trial

    spec = load_spec(args.file)
    print(f"{args.file}: {spec.trials} trials, {len(spec.seeds)} seeds per point, ok")
    trials = []
    for _ in range(min(spec.trials, 5)):
        trials.append(next_trial(spec, trials))
        print(
            f"  trial {trials[-1].number}: {json.dumps(trials[-1].params)} seed {trials[-1].seed}"
        )
    return 0


def _run(args: argparse.Namespace) -> int:
    from mimic.sweeps.local import run_local

    spec = load_spec(args.file)
    trials = run_local(spec, Path(args.out))
    states = [t.record.state for t in trials]
    print(
        f"{len(trials)} trials: " + ", ".join(f"{states.count(s)} {s}" for s in sorted(set(states)))
    )
    print(f"summary: {Path(args.out) / 'sweep.json'}")
    return 0 if "complete" in states else 1
