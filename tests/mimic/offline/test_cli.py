"""The offline CLI: per-checkpoint evaluation stored with the train run, a stage run, stats
and a Minari export."""

import json

import minari

from mimic.cli import main


def test_behaviour_evaluation_is_stored_with_the_train_run(behaviour_run, capsys):
    assert main(["dataset", "evaluate", str(behaviour_run.path), "--episodes", "2"]) == 0
    record = json.loads((behaviour_run.evals / "behaviour.json").read_text())
    rows = record["checkpoints"]
    assert [r["iteration"] for r in rows] == [10, 20, 30] and record["episodes"] == 2
    assert all({"mean", "std"} <= r["dtw_cost"].keys() and r["length"]["mean"] >= 1 for r in rows)
    assert "iteration       30" in capsys.readouterr().out


def test_bc_stage_from_the_command_line_then_stats_and_export(dataset_run, tmp_path, capsys):
    cfg = tmp_path / "bc.yaml"
    cfg.write_text(f"dataset: {dataset_run.latest_checkpoint()}\nepochs: 2\neval_every: 2\n"
                   "eval_episodes: 1\npolicy: {hidden: [8], value_hidden: [8]}\n")  # fmt: skip
    out = tmp_path / "bc"
    assert main(["bc", "run", str(cfg), "--out", str(out), "--quiet"]) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["epochs"] == 2 and result["eval_length"] >= 1
    assert main(["bc", "run", str(cfg), "--out", str(out)]) == 2  # an existing run
    assert main(["eval", str(out), "--episodes", "1"]) == 0  # a cloned policy is a policy
    capsys.readouterr()
    assert main(["dataset", "stats", str(dataset_run.path), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["transitions"] == dataset_run.read_result()["transitions"]
    assert main(["dataset", "export", str(dataset_run.path), "--minari", str(tmp_path / "m")]) == 0
    assert minari.MinariDataset(tmp_path / "m").total_steps == stats["transitions"]


def test_a_bad_stage_config_is_refused_naming_the_field(tmp_path, capsys):
    cfg = tmp_path / "d.yaml"
    cfg.write_text("dynamics_typo: 1\n")
    assert main(["dynamics", "fit", str(cfg), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "dataset" in err and "dynamics_typo" in err
    assert not (tmp_path / "r").exists()
