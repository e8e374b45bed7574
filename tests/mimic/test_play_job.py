"""The `play` job: a shipped policy to an MP4 with the reference ghost, through `mimic job run`;
the sidecar the API lists is the one the export writes."""

from pathlib import Path

import pytest
import yaml
from pydantic import ValidationError

from backend.routes.policies import read_sidecar
from mimic.jobs import validate_config
from mimic.jobs.runner import run_job
from mimic.learn.config import TrainConfig
from mimic.learn.shipped import export_policy
from mimic.learn.train import train
from mimic.runs.rundir import RunDir

SMOKE = Path(__file__).parents[2] / "configs" / "smoke_deepmimic.yaml"


def test_a_trained_policy_plays_to_a_clip_with_its_ghost(tmp_path):
    doc = yaml.safe_load(SMOKE.read_text())
    doc.update(iterations=1, eval_episodes=0)
    train(TrainConfig.model_validate(doc), RunDir(tmp_path / "train"))
    shipped = tmp_path / "policies" / "walk.pt"  # as the service names it: policy:walk
    shipped.parent.mkdir()
    export_policy(tmp_path / "train", shipped, eval_episodes=0)
    sidecar = read_sidecar("walk", shipped.stat().st_size, shipped.with_suffix(".json"))
    assert sidecar.problem is None and sidecar.env_id == "mimic/HumanoidImitate-v0"
    job = RunDir(tmp_path / "play")
    config = {"source": str(shipped), "seconds": 1.0, "width": 64, "height": 64}
    job.write_job("play", validate_config("play", config).model_dump())
    assert run_job(job.path) == 0
    result = job.read_result()
    assert result["ghost"] and result["env_id"] == "mimic/HumanoidImitate-v0"
    assert result["frames"] == 30 and sum(result["episode_lengths"]) >= 30
    assert (job.path / "clips" / "play.mp4").stat().st_size > 1000
    assert (job.path / "clips" / "play.png").exists()


def test_a_missing_source_is_refused_naming_it(tmp_path):
    with pytest.raises(ValidationError) as e:
        validate_config("play", {"source": str(tmp_path / "nothing")})
    assert e.value.errors()[0]["loc"] == ("source",)
