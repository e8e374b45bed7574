"""Every YAML in configs/ validates, and each algorithm's smoke config runs end to end."""

from pathlib import Path

import pytest

from mimic.learn.config import TrainConfig
from mimic.learn.train import train
from mimic.runs.rundir import RunDir

CONFIGS = Path(__file__).parents[3] / "configs"
# offline_*.yaml are studies of several stages (tests/mimic/offline/test_study.py)
ALL = sorted(p.name for p in CONFIGS.glob("*.yaml") if not p.name.startswith("offline_"))


@pytest.mark.parametrize("name", ALL)
def test_config_validates(config_doc, name):
    TrainConfig.model_validate(config_doc(name))


def test_an_algorithm_config_for_each_learner_and_skill():
    for name in ("deepmimic_walk", "amp_walk", "amp_spinkick", "amp_heading"):
        assert f"{name}.yaml" in ALL
    for algo in ("ppo", "trpo", "npg", "amp", "gail", "gaifo", "bc", "deepmimic"):
        assert f"smoke_{algo}.yaml" in ALL


@pytest.mark.parametrize("algo", ["ppo", "trpo", "npg", "gail", "gaifo", "bc"])
def test_smoke_config_runs(config_doc, tmp_path, algo):
    result = train(TrainConfig.model_validate(config_doc(f"smoke_{algo}.yaml")), RunDir(tmp_path))
    assert result["iterations"] == 3
    rows = RunDir(tmp_path).read_metrics()
    assert len(rows) == 3
    if algo in ("gail", "gaifo"):
        assert {"disc_loss", "disc_accuracy", "disc_expert_score", "disc_agent_score"} <= set(
            rows[-1]
        )


@pytest.mark.parametrize("algo", ["deepmimic", "amp"])
def test_humanoid_smoke_config_runs(config_doc, tmp_path, algo):
    result = train(TrainConfig.model_validate(config_doc(f"smoke_{algo}.yaml")), RunDir(tmp_path))
    assert result["iterations"] == 2
    assert {"dtw_cost", "pose_error", "length"} <= set(result["eval"])
    if algo == "amp":
        row = RunDir(tmp_path).read_metrics()[-1]
        assert 0 <= row["style_reward_mean"] <= 2 and "disc_grad_penalty" in row
