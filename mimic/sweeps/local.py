"""`mimic sweep run FILE.yaml`: a sweep on this machine without the service.

Each trial is a run directory under OUT (trial_0000, ...) run by `mimic job run` in its own
process, `budget.concurrency` at once; a trial the pruner stops gets SIGTERM, so it writes a
checkpoint and exits (it can be resumed with `mimic job run DIR`). OUT/sweep.json holds the
trials as they stand (rewritten after each change).
"""

import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mimic.atomic import write_atomic
from mimic.jobs.kinds import get_kind
from mimic.runs.context import EXIT_OK
from mimic.runs.rundir import RunDir
from mimic.sweeps.planner import (
    TrialRecord,
    best_trial,
    importances,
    next_trial,
    objective_value,
    prune_decisions,
)
from mimic.sweeps.spec import SweepSpec, check_points

RUN_COMMAND = [sys.executable, "-c", "import sys; from mimic.cli import main; sys.exit(main())"]


@dataclass
class LocalTrial:
    record: TrialRecord
    run_dir: RunDir
    proc: subprocess.Popen | None = None
    pruned_step: int | None = None
    error: str | None = None


def series(run_dir: RunDir, metric: str) -> dict[int, float]:
    return {int(r["step"]): float(r[metric]) for r in run_dir.read_metrics() if metric in r}


def run_local(
    spec: SweepSpec,
    out: Path,
    poll_s: float = 0.2,
    say: Callable[[str], None] = print,
) -> list[LocalTrial]:
    kind = get_kind(spec.base.kind)
    check_points(spec, kind.config_model, spec.base.config)
    out.mkdir(parents=True, exist_ok=True)
    trials: list[LocalTrial] = []
    records: list[TrialRecord] = []
    running: list[LocalTrial] = []
    try:
        while True:
            while len(running) < spec.budget.concurrency:
                record = next_trial(spec, records)
                if record is None:
                    break
                trial = _start(spec, out, record)
                records.append(record)
                trials.append(trial)
                running.append(trial)
                say(f"trial {record.number} started: {record.params} seed {record.seed}")
            if not running:
                break
            time.sleep(poll_s)
            changed = _prune(spec, records, running)
            for trial in [t for t in running if t.proc.poll() is not None]:
                running.remove(trial)
                _finish(spec, trial)
                changed = True
                r = trial.record
                say(
                    f"trial {r.number} {r.state}"
                    + (f": {r.value:.6g}" if r.value is not None else "")
                )
            if changed:
                write_summary(spec, out, trials)
    finally:
        for trial in running:  # interrupted: stop the runs (each checkpoints), keep the record
            trial.proc.send_signal(signal.SIGTERM)
        for trial in running:
            trial.proc.wait()
        write_summary(spec, out, trials)
    return trials


def _start(spec: SweepSpec, out: Path, record: TrialRecord) -> LocalTrial:
    run_dir = RunDir(out / f"trial_{record.number:04d}")
    run_dir.write_job(
        spec.base.kind, spec.trial_config(spec.base.config, record.params, record.seed)
    )
    log = (run_dir.path / "log.txt").open("ab")
    proc = subprocess.Popen(
        [*RUN_COMMAND, "job", "run", str(run_dir.path)], stdout=log, stderr=subprocess.STDOUT
    )
    log.close()
    return LocalTrial(record=record, run_dir=run_dir, proc=proc)


def _prune(spec: SweepSpec, records: list[TrialRecord], running: list[LocalTrial]) -> bool:
    if spec.pruner.type == "none":
        return False
    fresh = []
    for trial in running:
        if trial.pruned_step is not None:
            continue
        values = series(trial.run_dir, spec.intermediate_metric)
        if values != trial.record.intermediate:
            trial.record.intermediate = values
            fresh.append(trial)
    decisions = prune_decisions(spec, records, [t.record.number for t in fresh])
    for trial in fresh:
        prune, attrs = decisions.get(trial.record.number, (False, {}))
        trial.record.pruner_attrs = attrs
        if prune:
            trial.pruned_step = max(trial.record.intermediate)
            trial.record.state = "pruned"
            trial.proc.send_signal(signal.SIGTERM)
    return bool(fresh)


def _finish(spec: SweepSpec, trial: LocalTrial) -> None:
    rc = trial.proc.returncode
    record = trial.record
    if trial.pruned_step is not None:
        record.intermediate = series(trial.run_dir, spec.intermediate_metric)
        return
    if rc != EXIT_OK:
        record.state, trial.error = "failed", f"exit status {rc}; see {trial.run_dir.path}/log.txt"
        return
    values = series(trial.run_dir, spec.objective.metric)
    record.value = objective_value(spec, [values[s] for s in sorted(values)])
    if record.value is None:
        record.state, trial.error = "failed", f"no finite {spec.objective.metric!r} was logged"
    else:
        record.state = "complete"


def summary(spec: SweepSpec, trials: list[LocalTrial]) -> dict[str, Any]:
    records = [t.record for t in trials]
    best = best_trial(spec, records)
    rows = []
    for t in trials:
        row = asdict(t.record)
        row.pop("pruner_attrs")
        row["intermediate"] = {str(k): v for k, v in t.record.intermediate.items()}
        row.update(run_dir=str(t.run_dir.path), pruned_step=t.pruned_step, error=t.error)
        rows.append(row)
    return {
        "objective": spec.objective.model_dump(),
        "best": None if best is None else best.number,
        "importances": importances(spec, records),
        "trials": rows,
    }


def write_summary(spec: SweepSpec, out: Path, trials: list[LocalTrial]) -> None:
    doc = json.dumps(summary(spec, trials), indent=2, default=str)
    write_atomic(out / "sweep.json", doc.encode())
