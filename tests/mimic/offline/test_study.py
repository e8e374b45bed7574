"""Study files: the shipped ones validate; stages chain by @NAME; bad files name the field."""

from pathlib import Path

import pytest
import yaml

from mimic.errors import ConfigError
from mimic.jobs.study import check_study, run_study

CONFIGS = Path(__file__).parents[3] / "configs"


@pytest.mark.parametrize(
    "name",
    ["offline_walk_study.yaml", "offline_spinkick_study.yaml", "offline_spinkick_small.yaml"],
)
def test_shipped_studies_validate(name):
    stages = check_study(yaml.safe_load((CONFIGS / name).read_text()))
    kinds = [s["kind"] for s in stages]
    assert kinds.count("dataset") == 3 and kinds.count("bc") == 3 and kinds.count("milo") == 2
    milo = {s["config"]["discriminator"]["kind"] for s in stages if s["kind"] == "milo"}
    assert milo == {"rff", "neural"}


def test_spinkick_study_keeps_the_thesis_numbers():
    stages = check_study(yaml.safe_load((CONFIGS / "offline_spinkick_study.yaml").read_text()))
    by = {s["name"]: s["config"] for s in stages}
    assert by["d1"]["horizon"] == 10.0 and by["d1"]["transitions"] == 1_000_000
    assert by["dynamics"]["epochs"] == 500  # the rest are DynamicsConfig's Table 6.2 defaults


def test_bad_studies_name_the_field():
    with pytest.raises(ConfigError) as e:
        check_study({"stages": [{"name": "m", "kind": "bc", "config": {"dataset": "@nope"}}]})
    assert e.value.field == "stages.0.config.dataset"
    with pytest.raises(ConfigError) as e:
        check_study({"stages": [{"name": "a", "kind": "nope", "config": {}}]})
    assert e.value.field == "stages.0.kind"
    with pytest.raises(ConfigError) as e:
        check_study({"stages": []})
    assert e.value.field == "stages"


def test_stages_chain_by_name_and_a_finished_stage_is_not_rerun(behaviour_run, tmp_path):
    doc = {"stages": [
        {"name": "d", "kind": "dataset",
         "config": {"behaviour": str(behaviour_run.path), "transitions": 60, "eval_episodes": 1,
                    "horizon": 1.0}},
        {"name": "bc", "kind": "bc",
         "config": {"dataset": "@d", "epochs": 2, "eval_every": 2, "eval_episodes": 1,
                    "policy": {"hidden": [8], "value_hidden": [8]}}},
    ]}  # fmt: skip
    result = run_study(doc, tmp_path)
    assert set(result["results"]) == {"d", "bc"} and result["results"]["bc"]["epochs"] == 2
    job = yaml.safe_load((tmp_path / "bc" / "job.yaml").read_text())
    assert job["config"]["dataset"].startswith(str(tmp_path / "d" / "checkpoints" / "ckpt_"))
    stamp = (tmp_path / "bc" / "result.json").stat().st_mtime_ns
    run_study(doc, tmp_path)
    assert (tmp_path / "bc" / "result.json").stat().st_mtime_ns == stamp
