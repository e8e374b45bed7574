"""Shipped policies: exported from a run, loaded without pickle, evaluated and played."""

import json
from pathlib import Path

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
import torch

from mimic.cli import main
from mimic.learn.checkpoint import CheckpointError
from mimic.learn.config import TrainConfig
from mimic.learn.evaluate import evaluate_policy
from mimic.learn.policy import load_policy
from mimic.learn.train import train
from mimic.runs.rundir import RunDir

CONFIGS = Path(__file__).parents[3] / "configs"


@pytest.fixture(scope="module")
def exported(tmp_path_factory, config_doc_module):
    tmp = tmp_path_factory.mktemp("shipped")
    doc = config_doc_module("smoke_deepmimic.yaml")
    doc.update(eval_episodes=0)
    train(TrainConfig.model_validate(doc), RunDir(tmp / "run"))
    out = tmp / "policies" / "walk.pt"
    assert main(["policy", "export", str(tmp / "run"), "-o", str(out), "--episodes", "1"]) == 0
    return tmp, out


@pytest.fixture(scope="module")
def config_doc_module():
    import yaml

    return lambda name: yaml.safe_load((CONFIGS / name).read_text())


def test_the_file_holds_the_policy_only_and_loads_without_pickle(exported):
    tmp, out = exported
    doc = torch.load(out, weights_only=True)
    assert doc["format"] == "mimiclab-policy" and doc["version"] == 1
    keys = set(doc["state_dict"])
    assert "obs_norm.mean" in keys and "obs_norm.std_floor" in keys and "log_std" in keys
    assert all(k.startswith(("mean_net.", "obs_norm.", "log_std", "action_")) for k in keys)
    ckpt = RunDir(tmp / "run").latest_checkpoint()
    assert out.stat().st_size < ckpt.stat().st_size / 2  # no optimiser, value net or env states
    _, shipped, _ = load_policy(out)
    _, trained, _ = load_policy(tmp / "run")
    for (k, a), (_, b) in zip(
        shipped.state_dict().items(), trained.state_dict().items(), strict=True
    ):
        assert torch.equal(a, b), k


def test_the_sidecar_says_what_the_service_lists(exported):
    _, out = exported
    sidecar = json.loads(out.with_suffix(".json").read_text())
    assert sidecar["format"] == "mimiclab-policy" and sidecar["name"] == "walk"
    assert sidecar["env"]["id"] == "mimic/HumanoidImitate-v0"
    assert sidecar["env"]["action_scaling"] == "none"
    assert sidecar["samples"] > 0 and sidecar["iterations"] == 2 and sidecar["seed"] == 0
    assert sidecar["file_bytes"] == out.stat().st_size
    assert sidecar["evaluation"]["episodes"] == 1
    assert {"length", "pose_error", "dtw_cost"} <= set(sidecar["evaluation"])


def test_eval_of_the_shipped_file_equals_eval_of_the_run(exported, capsys):
    tmp, out = exported
    capsys.readouterr()
    assert main(["eval", str(out), "--episodes", "2", "--json"]) == 0
    shipped = json.loads(capsys.readouterr().out)
    assert main(["eval", str(tmp / "run"), "--episodes", "2", "--json"]) == 0
    trained = json.loads(capsys.readouterr().out)
    assert shipped["num_episodes"] == 2
    assert shipped["episodes"] == trained["episodes"]


def test_play_writes_seconds_of_video_with_a_poster(exported, capsys):
    tmp, out = exported
    video = tmp / "walk.mp4"
    assert main(["play", str(out), "-o", str(video), "--seconds", "2", "--size", "160", "120"]) == 0
    assert imageio_ffmpeg.count_frames_and_secs(str(video))[0] == 60  # 2 s at 30 Hz
    assert iio.imread(video.with_suffix(".png")).shape == (120, 160, 3)
    assert "2.0 s of walk.pt" in capsys.readouterr().out


def test_bad_input_is_refused_with_the_reason(exported, tmp_path, capsys):
    _, out = exported
    assert main(["play", str(out), "-o", str(tmp_path / "x.avi")]) == 2
    assert "-o must name an .mp4 file" in capsys.readouterr().err
    broken = tmp_path / "broken.pt"
    broken.write_bytes(out.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="broken.pt"):
        load_policy(broken)
    assert main(["policy", "export", str(tmp_path / "none"), "-o", str(tmp_path / "p.pt")]) == 2
    assert "neither a run directory nor a checkpoint file" in capsys.readouterr().err
    assert not (tmp_path / "p.pt").exists()


def test_an_evaluation_can_keep_the_joint_trajectory_for_the_dashboard(exported):
    _, out = exported
    cfg, policy, _ = load_policy(out)
    record = evaluate_policy(
        policy, cfg.env.id, cfg.env.kwargs, 2, seed=3, scaling="none", trajectory_frames=5
    )
    traj = record["trajectory"]
    assert traj["fps"] == 30.0 and len(traj["parents"]) == 15 and traj["parents"][0] == -1
    assert np.asarray(traj["frames"]).shape == (5, 15, 3)  # the first episode's first frames
    assert np.asarray(traj["reference"]).shape == (5, 15, 3)
    assert 0.5 < traj["frames"][0][0][1] < 1.2  # y up: the root at hip height
    assert "trajectory" not in evaluate_policy(policy, cfg.env.id, cfg.env.kwargs, 1, seed=3)


def test_reevaluate_replaces_only_the_evaluation_of_its_own_sidecar(exported, tmp_path, capsys):
    _, out = exported
    copy = tmp_path / "old.pt"
    copy.write_bytes(out.read_bytes())
    before = json.loads(out.with_suffix(".json").read_text())
    old = {**before, "evaluation": {"episodes": 1, "seed": 1, "pose_error": {"mean": 9.0}}}
    copy.with_suffix(".json").write_text(json.dumps(old))  # as written before success/MPJPE
    assert main(["policy", "reevaluate", str(copy), "--episodes", "2", "--seed", "7"]) == 0
    after = json.loads(copy.with_suffix(".json").read_text())
    ev = after.pop("evaluation")
    assert after == {k: v for k, v in old.items() if k != "evaluation"}
    assert ev["episodes"] == 2 and ev["seed"] == 7
    assert {"success", "mpjpe_mm", "pose_error", "dtw_cost"} <= set(ev)
    capsys.readouterr()
    assert main(["eval", str(copy), "--episodes", "2", "--seed", "7", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pose_error"] == ev["pose_error"]  # the same run

    other = {**before, "sha256": "0" * 64}  # a sidecar of another file: refused, unchanged
    copy.with_suffix(".json").write_text(json.dumps(other))
    assert main(["policy", "reevaluate", str(copy)]) == 2
    assert "belongs to another file" in capsys.readouterr().err
    assert json.loads(copy.with_suffix(".json").read_text()) == other
