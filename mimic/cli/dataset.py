"""`mimic dataset build|stats|export`: behaviour datasets (mimic/offline/dataset.py)."""

import argparse
import json

from mimic.cli.stage import add_stage_command


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("dataset", help="behaviour datasets from training checkpoints")
    cmds = group.add_subparsers(dest="command", required=True)
    add_stage_command(cmds, "build", "dataset", "measure checkpoints and collect a dataset")
    ev = cmds.add_parser("evaluate", help="per checkpoint of a train run: DTW cost and length")
    ev.add_argument("run", help="a train run directory")
    ev.add_argument("--episodes", type=int, default=8, help="K episodes per checkpoint")
    ev.add_argument("--horizon", type=float, help="episode horizon in s (default: the run's)")
    ev.add_argument("--deterministic", action="store_true", help="mean actions, no sampling")
    ev.add_argument("--seed", type=int, default=0)
    ev.set_defaults(func=_evaluate)
    stats = cmds.add_parser("stats", help="DTW cost and length statistics of a dataset")
    stats.add_argument("dataset", help="dataset file (.pt), a dataset run dir or a Minari dir")
    stats.add_argument("--bins", type=int, default=20)
    stats.add_argument("--json", action="store_true")
    stats.set_defaults(func=_stats)
    export = cmds.add_parser("export", help="write a dataset in the Minari format")
    export.add_argument("dataset", help="dataset file (.pt) or a dataset run dir")
    export.add_argument("--minari", required=True, metavar="DIR", help="new Minari directory")
    export.add_argument("--id", default="mimiclab/behaviour-v0", help="Minari dataset id")
    export.set_defaults(func=_export)


def _load(source: str):
    from pathlib import Path

    from mimic.cli import CommandError
    from mimic.offline.dataset import load_dataset
    from mimic.runs.rundir import RunDir

    path = Path(source)
    if path.is_dir() and (path / "checkpoints").is_dir():  # a dataset run directory
        latest = RunDir(path).latest_checkpoint()
        if latest is None:
            raise CommandError(f"{source}: the run has no dataset yet (checkpoints/latest)")
        path = latest
    try:
        return load_dataset(path)
    except (OSError, ValueError) as e:
        raise CommandError(str(e)) from None


def _evaluate(args: argparse.Namespace) -> int:
    """Writes RUN/eval/behaviour.json: the evaluation record of every checkpoint."""
    from mimic.cli import CommandError
    from mimic.learn.evaluate import write_eval_record
    from mimic.offline.dataset import evaluate_checkpoints
    from mimic.runs.rundir import RunDir

    if args.episodes < 1:
        raise CommandError(f"--episodes must be at least 1, got {args.episodes}")
    try:
        records = evaluate_checkpoints(args.run, args.episodes, args.horizon,
                                       not args.deterministic, args.seed)  # fmt: skip
    except (OSError, ValueError) as e:
        raise CommandError(str(e)) from None
    record = {"checkpoints": records, "episodes": args.episodes,
              "stochastic": not args.deterministic}  # fmt: skip
    path = write_eval_record(RunDir(args.run), "behaviour", record)
    for r in records:
        c, n = r["dtw_cost"], r["length"]
        print(f"  iteration {r['iteration']:8d}  DTW cost {c['mean']:8.2f} ± {c['std']:6.2f}"
              f"  length {n['mean']:7.1f} ± {n['std']:5.1f}")  # fmt: skip
    print(f"wrote {path}")
    return 0


def _stats(args: argparse.Namespace) -> int:
    from mimic.offline.dataset import episode_statistics

    stats = episode_statistics(_load(args.dataset).episodes, args.bins)
    if args.json:
        print(json.dumps(stats, indent=2))
        return 0
    c, n = stats["dtw_cost"], stats["length"]
    print(f"{stats['episodes']} episodes, {stats['transitions']} transitions")
    print(f"  DTW cost  {c['mean']:10.2f} ± {c['std']:.2f}")
    print(f"  length    {n['mean']:10.2f} ± {n['std']:.2f}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from mimic.cli import CommandError
    from mimic.offline.minari_io import write_minari

    try:
        path = write_minari(_load(args.dataset), args.minari, args.id)
    except ValueError as e:
        raise CommandError(str(e)) from None
    print(f"wrote {path}")
    return 0
