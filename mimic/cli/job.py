"""`mimic job run RUN_DIR`: run a prepared job (docs/run-directory.md) in the foreground."""

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("job", help="run prepared jobs")
    cmds = group.add_subparsers(dest="command", required=True)
    run = cmds.add_parser("run", help="run the job in RUN_DIR/job.yaml (resumes if checkpointed)")
    run.add_argument("run_dir")
    run.set_defaults(func=lambda args: _run(args.run_dir))


def _run(run_dir: str) -> int:
    from mimic.jobs.runner import run_job

    return run_job(run_dir)
