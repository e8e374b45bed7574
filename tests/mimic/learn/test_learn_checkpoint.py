import pickle

import numpy as np
import pytest
import torch

from mimic.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from mimic.learn.config import TrainConfig
from mimic.learn.train import train
from mimic.runs.rundir import RunDir


def test_round_trip_keeps_tensors_arrays_and_strings(tmp_path):
    path = tmp_path / "c.pt"
    payload = {"a": torch.arange(3), "b": {"x": np.eye(2), "s": "text"}, "n": [1, 2.5]}
    save_checkpoint(path, payload)
    back = load_checkpoint(path)
    assert torch.equal(back["a"], payload["a"])
    np.testing.assert_array_equal(back["b"]["x"], np.eye(2))
    assert isinstance(back["b"]["x"], np.ndarray)
    assert back["b"]["s"] == "text" and back["n"] == [1, 2.5]
    # the file loads under the safe unpickler on its own, too
    assert torch.load(path, weights_only=True)["format"] == "mimiclab-train-checkpoint"


class Foreign:
    pass


def test_foreign_corrupt_and_untagged_files_are_refused(tmp_path):
    foreign = tmp_path / "foreign.pt"
    foreign.write_bytes(pickle.dumps(Foreign()))
    with pytest.raises(CheckpointError, match="not a loadable MimicLab checkpoint"):
        load_checkpoint(foreign)
    good = tmp_path / "good.pt"
    save_checkpoint(good, {"a": torch.zeros(1000)})
    cut = tmp_path / "cut.pt"
    cut.write_bytes(good.read_bytes()[:300])
    with pytest.raises(CheckpointError, match="cut.pt: not a loadable"):
        load_checkpoint(cut)
    plain = tmp_path / "plain.pt"
    torch.save({"weights": torch.zeros(2)}, plain)
    with pytest.raises(CheckpointError, match="not a MimicLab training checkpoint"):
        load_checkpoint(plain)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_resume_refuses_a_run_whose_experiment_changed(tmp_path, config_doc):
    doc = config_doc("smoke_ppo.yaml")
    train(TrainConfig.model_validate(doc), RunDir(tmp_path))
    doc["iterations"] = 5  # more iterations: fine
    train(TrainConfig.model_validate(doc), RunDir(tmp_path))
    assert len(RunDir(tmp_path).read_metrics()) == 5
    doc["iterations"] = 8
    doc["algo"]["actor_lr"] = 1e-2  # another experiment: refused, nothing written
    before = RunDir(tmp_path).metrics_file.read_text()
    with pytest.raises(CheckpointError, match="'algo' config differs"):
        train(TrainConfig.model_validate(doc), RunDir(tmp_path))
    assert RunDir(tmp_path).metrics_file.read_text() == before


def test_checkpoint_holds_what_the_issue_lists(tmp_path, config_doc):
    train(TrainConfig.model_validate(config_doc("smoke_gail.yaml")), RunDir(tmp_path))
    state = load_checkpoint(RunDir(tmp_path).latest_checkpoint())
    assert set(state["networks"]) == {"policy", "value", "discriminator"}
    assert "obs_norm.mean" in state["networks"]["policy"]
    assert "in_norm.mean" in state["networks"]["discriminator"]
    assert set(state["optimisers"]) == {"actor", "critic", "discriminator"}
    assert set(state["rng"]) == {"torch", "generator"}
    assert state["iteration"] == 2 and state["samples"] > 0
    assert len(state["envs"]) == 2
