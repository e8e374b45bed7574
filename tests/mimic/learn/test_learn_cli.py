import json
import subprocess
import sys
from pathlib import Path

import yaml

from mimic.cli import main
from mimic.jobs import validate_config
from mimic.runs.rundir import RunDir

CONFIGS = Path(__file__).parents[3] / "configs"
SMOKE_PPO = str(CONFIGS / "smoke_ppo.yaml")
SMOKE_BC = str(CONFIGS / "smoke_bc.yaml")


def test_train_writes_the_run_directory_a_worker_would(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "train",
            SMOKE_PPO,
            "--out",
            str(out),
            "--quiet",
            "--set",
            "iterations=2",
            "--set",
            "algo.actor_lr=1e-3",
        ]
    )
    assert code == 0
    run = RunDir(out)
    kind, config = run.read_job()
    assert kind == "train"
    assert config["iterations"] == 2 and config["algo"]["actor_lr"] == 1e-3
    validate_config(kind, config)  # what the API and `mimic job run` accept
    rows = run.read_metrics()
    assert [r["step"] for r in rows] == [0, 1]
    for key in (
        "samples",
        "wall_time",
        "episode_return",
        "value_loss",
        "kl",
        "clip_fraction",
        "entropy",
        "samples_per_s",
        "rollout_samples_per_s",
    ):
        assert key in rows[-1], key
    # end to end (sampling and update) is never above the rollout's rate alone
    assert rows[-1]["samples_per_s"] <= rows[-1]["rollout_samples_per_s"]
    assert run.latest_checkpoint().name == "ckpt_00000001.pt"
    assert json.loads((out / "eval" / "final.json").read_text())["num_episodes"] == 1
    assert run.read_result()["iterations"] == 2
    assert json.loads((out / "progress.json").read_text())["done"] == 2
    assert "done: 2 iterations" in capsys.readouterr().out

    # --resume continues the same run with more iterations
    assert main(["train", "--resume", str(out), "--set", "iterations=3", "--quiet"]) == 0
    assert [r["step"] for r in run.read_metrics()] == [0, 1, 2]
    capsys.readouterr()

    # eval of the run dir, as JSON
    assert main(["eval", str(out), "--episodes", "2", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["num_episodes"] == 2 and len(record["episodes"]) == 2
    assert record["checkpoint"].endswith("ckpt_00000002.pt")


def test_bad_input_is_refused_with_the_reason(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"algo": {"name": "ppo", "clip_ratio": 3}}))
    assert main(["train", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "algo.ppo.clip_ratio" in err and "less than 1" in err
    assert not (tmp_path / "r").exists()  # nothing written
    assert main(["train", str(bad), "--out", str(tmp_path / "r"), "--set", "nokey"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    assert main(["train", SMOKE_PPO]) == 2
    assert "exactly one of --out" in capsys.readouterr().err
    assert main(["eval", str(tmp_path), "--episodes", "1"]) == 2
    assert "has no checkpoint" in capsys.readouterr().err
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    assert main(["eval", str(junk)]) == 2
    assert "not a loadable MimicLab checkpoint" in capsys.readouterr().err


def test_existing_run_directory_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", SMOKE_BC, "--out", str(out), "--quiet"]) == 0
    before = (out / "metrics.jsonl").read_text()
    assert main(["train", SMOKE_BC, "--out", str(out), "--quiet"]) == 2
    assert (out / "metrics.jsonl").read_text() == before
    capsys.readouterr()
    assert main(["dynamics", "fit", "--resume", str(out)]) == 2  # a train run, not a stage's
    assert "a 'train' job, not a 'dynamics' one" in capsys.readouterr().err
    assert main(["train", "--resume", str(out), SMOKE_BC]) == 2
    assert "--resume takes its config from the run" in capsys.readouterr().err


def test_config_schemas_import_without_torch_or_mujoco():
    code = (
        "import sys, mimic.jobs as j; s = j.get_kind('train').config_model.model_json_schema();"
        "assert 'torch' not in sys.modules and 'mujoco' not in sys.modules;"
        "print(sorted(s['$defs']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    for model in ("PPOConfig", "TRPOConfig", "AMPConfig", "GAILConfig", "BCConfig"):
        assert model in out.stdout


def test_evaluate_job_writes_its_record_and_clip(tmp_path):
    train_dir = tmp_path / "train"
    assert main(["train", SMOKE_PPO, "--out", str(train_dir), "--quiet"]) == 0
    job = RunDir(tmp_path / "eval_job")
    job.write_job(
        "evaluate",
        {"source": str(train_dir), "episodes": 2, "video": True, "video_seconds": 1.0},
    )
    assert main(["job", "run", str(job.path)]) == 0
    record = json.loads((job.path / "eval" / "eval.json").read_text())
    assert record["num_episodes"] == 2 and record["checkpoint"].endswith("ckpt_00000002.pt")
    clip = job.path / "clips" / "eval.mp4"
    assert clip.stat().st_size > 1000 and clip.with_suffix(".png").exists()
    assert job.read_result()["return"]["mean"] == record["return"]["mean"]
    # a missing source is refused by the config model, a file that is no checkpoint by the run:
    # both are a bad config (exit status 2) naming the field, and leave no result
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    for source, said in [
        (tmp_path / "nothing", "neither a run directory nor a checkpoint file"),
        (tmp_path / "junk.pt", "config error in source: "),
    ]:
        bad = RunDir(tmp_path / f"bad_{source.name}")
        bad.write_job("evaluate", {"source": str(source)})
        proc = subprocess.run(
            [sys.executable, "-m", "mimic.cli", "job", "run", str(bad.path)],
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 2 and said in proc.stdout and "source" in proc.stdout
        assert bad.read_result() is None
