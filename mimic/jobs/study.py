"""A study: offline stages run one after another into one folder (configs/offline_*.yaml).

    stages:
      - {name: d2, kind: dataset, config: {...}}
      - {name: dyn, kind: dynamics, config: {dataset: "@d2", ...}}

Each stage runs through the job runner into OUT/<name> (a run directory like any job's);
"@NAME" in a config stands for the output file of the earlier stage NAME (its newest
checkpoint). A stage that already succeeded (result.json) is not run again, so a study
stopped half way continues where it was.
"""

from pathlib import Path
from typing import Any

from mimic.errors import ConfigError
from mimic.jobs.kinds import get_kind
from mimic.runs.context import EXIT_OK
from mimic.runs.rundir import RunDir


def _substitute(value: Any, outputs: dict[str, str], where: str) -> Any:
    if isinstance(value, dict):
        return {k: _substitute(v, outputs, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_substitute(v, outputs, f"{where}.{i}") for i, v in enumerate(value)]
    if isinstance(value, str) and value.startswith("@"):
        if value[1:] not in outputs:
            raise ConfigError(where, f"{value}: no earlier stage named {value[1:]!r}")
        return outputs[value[1:]]
    return value


def check_study(doc: Any) -> list[dict[str, Any]]:
    """The stages, validated up front: names unique, kinds known, configs valid once the
    references are filled in (with placeholder paths for outputs that do not exist yet)."""
    stages = doc.get("stages") if isinstance(doc, dict) else None
    if not isinstance(stages, list) or not stages:
        raise ConfigError("stages", "a study needs a non-empty list of stages")
    names: dict[str, str] = {}
    for i, stage in enumerate(stages):
        if not isinstance(stage, dict) or set(stage) != {"name", "kind", "config"}:
            raise ConfigError(f"stages.{i}", "each stage has exactly name, kind and config")
        if stage["name"] in names:
            raise ConfigError(f"stages.{i}.name", f"{stage['name']!r} appears twice")
        try:
            kind = get_kind(stage["kind"])
        except KeyError as e:
            raise ConfigError(f"stages.{i}.kind", str(e)) from None
        config = _substitute(stage["config"], names, f"stages.{i}.config")
        try:
            kind.config_model.model_validate(config)
        except ValueError as e:
            raise ConfigError(f"stages.{i}.config", str(e)) from None
        names[stage["name"]] = f"<output of {stage['name']}>"
    return stages


def run_study(doc: dict[str, Any], out: str | Path, on_stage=lambda name, kind: None) -> dict:
    from mimic.jobs.runner import run_job

    stages = check_study(doc)
    out = Path(out)
    outputs: dict[str, str] = {}
    results = {}
    for i, stage in enumerate(stages):
        run_dir = RunDir(out / stage["name"])
        if run_dir.read_result() is None:
            config = _substitute(stage["config"], outputs, f"stages.{i}.config")
            if not run_dir.job_file.exists():
                run_dir.write_job(stage["kind"], config)
            on_stage(stage["name"], stage["kind"])
            status = run_job(run_dir.path)
            if status != EXIT_OK:
                return {"stopped_at": stage["name"], "status": status, "results": results}
        latest = run_dir.latest_checkpoint()
        outputs[stage["name"]] = str(latest) if latest else str(run_dir.path)
        results[stage["name"]] = run_dir.read_result()
    return {"results": results}
