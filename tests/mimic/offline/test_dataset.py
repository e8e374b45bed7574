"""Behaviour datasets: per-checkpoint statistics, bands, the statistics table, the file."""

import json

import numpy as np
import pytest

from mimic.errors import ConfigError
from mimic.jobs.offline import run_dataset
from mimic.offline.config import DatasetConfig
from mimic.offline.dataset import Episode, OfflineDataset, build_dataset, episode_statistics
from mimic.runs.context import JobContext
from mimic.runs.rundir import RunDir


def _episode(length: int, cost: float, source: int = 0) -> Episode:
    return Episode(
        obs=np.arange((length + 1) * 2, dtype=np.float32).reshape(length + 1, 2),
        actions=np.ones((length, 1), np.float32) * length,
        terminated=length < 5,
        fallen=np.r_[np.zeros(length - 1, bool), length < 5],
        dtw_cost=cost,
        source=source,
    )


def test_statistics_table_and_histograms():
    eps = [_episode(2, 10.0), _episode(4, 20.0), _episode(6, 60.0)]
    stats = episode_statistics(eps, bins=2)
    assert stats["episodes"] == 3 and stats["transitions"] == 12
    assert stats["dtw_cost"]["mean"] == pytest.approx(30.0)
    assert stats["dtw_cost"]["std"] == pytest.approx(np.std([10, 20, 60]))
    assert stats["length"] == {"mean": pytest.approx(4.0), "std": pytest.approx(np.std([2, 4, 6]))}
    assert stats["dtw_cost_histogram"] == {"counts": [2, 1], "edges": [10.0, 35.0, 60.0]}


def test_transitions_pair_each_state_with_its_successor(tmp_path):
    d = OfflineDataset({"id": "x", "kwargs": {}, "action_scaling": "none"},
                       [_episode(2, 1.0), _episode(3, 2.0, 1)])  # fmt: skip
    t = d.transitions()
    assert t["obs"].shape == (5, 2) and t["actions"].shape == (5, 1)
    np.testing.assert_array_equal(t["next_obs"][:2], d.episodes[0].obs[1:])
    np.testing.assert_array_equal(t["obs"][2:], d.episodes[1].obs[:-1])
    assert t["terminated"].tolist() == [False, True, False, False, True]
    d.save(tmp_path / "d.pt")
    back = OfflineDataset.load(tmp_path / "d.pt")
    assert back.env == d.env and [e.dtw_cost for e in back.episodes] == [1.0, 2.0]
    for a, b in zip(d.episodes, back.episodes, strict=True):
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.fallen, b.fallen)


def test_dataset_stage_measures_every_checkpoint_and_reaches_the_target(dataset_run):
    result = dataset_run.read_result()
    assert result["checkpoints_measured"] == 3 and result["transitions"] >= 400
    behaviour = json.loads((dataset_run.evals / "behaviour.json").read_text())["checkpoints"]
    assert [r["iteration"] for r in behaviour] == [10, 20, 30]
    data = OfflineDataset.load(dataset_run.latest_checkpoint())
    assert data.num_transitions == result["transitions"]
    assert data.env["id"] == "mimic/HumanoidImitate-v0"
    # measured like an evaluation: the run's training-only pose_termination is not inherited
    assert data.env["kwargs"]["pose_termination"] is None and data.env["kwargs"]["horizon"] == 1.0
    # the episodes keep the env's DTW cost: at least one per step missing to the horizon
    horizon = 30 + 2  # samples of a 1 s episode at 30 Hz, the reset's and the DTW end included
    for e in data.episodes:
        assert e.dtw_cost >= horizon - (e.length + 1) - 1e-9
        assert e.length <= 30
    table = json.loads((dataset_run.evals / "dataset.json").read_text())
    assert table["episodes"] == len(data.episodes)
    term = json.loads((dataset_run.evals / "termination.json").read_text())
    assert term["falls"] > 0 and term["recall"] > 0.5 and term["precision"] > 0.5


def test_cost_band_keeps_only_checkpoints_inside_it(dataset_run, behaviour_run):
    behaviour = json.loads((dataset_run.evals / "behaviour.json").read_text())["checkpoints"]
    costs = sorted(r["dtw_cost"]["mean"] for r in behaviour)
    low = costs[0]
    cfg = DatasetConfig(behaviour=str(behaviour_run.path), transitions=50, eval_episodes=3,
                        horizon=1.0, cost_band=(low - 1e-6, low + 1e-6))  # fmt: skip
    data, records = build_dataset(cfg)
    assert [r["kept"] for r in records].count(True) == 1
    assert {e.source for e in data.episodes} == {0} and len(data.sources) == 1
    by_iteration = build_dataset(
        DatasetConfig(
            behaviour=str(behaviour_run.path),
            transitions=10,
            eval_episodes=1,
            horizon=1.0,
            iterations=(15, 25),
        )  # fmt: skip
    )[1]
    assert [r["iteration"] for r in by_iteration] == [20]


def test_an_empty_band_is_a_config_error_naming_the_band(behaviour_run, tmp_path):
    cfg = DatasetConfig(behaviour=str(behaviour_run.path), transitions=10, eval_episodes=1,
                        horizon=1.0, cost_band=(1e6, 2e6))  # fmt: skip
    with pytest.raises(ConfigError) as e:
        run_dataset(cfg, JobContext(RunDir(tmp_path / "run")))
    assert e.value.field == "cost_band" and "measured mean DTW costs" in e.value.message
    assert not (tmp_path / "run" / "checkpoints").exists() or not any(
        (tmp_path / "run" / "checkpoints").glob("ckpt_*")
    )


def test_bands_are_checked_by_the_config():
    with pytest.raises(ValueError, match="cost_band"):
        DatasetConfig(behaviour="x", cost_band=(3, 1))
    with pytest.raises(ValueError, match="empty list"):
        DatasetConfig(behaviour=[])


def test_shipped_policy_files_are_behaviour_policies_with_their_sidecar_iteration(
    behaviour_run, tmp_path
):
    from mimic.learn.checkpoint import load_checkpoint, save_checkpoint
    from mimic.learn.shipped import export_policy

    ckpts = sorted(behaviour_run.checkpoints.glob("ckpt_*.pt"))
    trained = tmp_path / "ckpt.pt"  # as a training run writes it: with samples and wall time
    save_checkpoint(trained, {**load_checkpoint(ckpts[1]), "samples": 1, "wall_time": 1.0})
    shipped = export_policy(trained, tmp_path / "mid.pt", eval_episodes=0)
    assert shipped["iterations"] == 21  # the checkpoint of iteration 20
    cfg = DatasetConfig(behaviour=[str(ckpts[0]), str(tmp_path / "mid.pt")], transitions=50,
                        eval_episodes=1, horizon=1.0, iterations=(15, 25))  # fmt: skip
    dataset, records = build_dataset(cfg)
    assert [r["iteration"] for r in records] == [20]  # iteration 10 is outside the band
    assert records[0]["checkpoint"] == str(tmp_path / "mid.pt")
    assert dataset.num_transitions >= 50
    # a run directory and a file in one list: all the run's checkpoints, then the file
    mixed = cfg.model_copy(update={"behaviour": [str(behaviour_run.path), str(tmp_path / "mid.pt")],
                                   "iterations": None})  # fmt: skip
    _, records = build_dataset(mixed)
    assert [r["iteration"] for r in records] == [10, 20, 30, 20]
    with pytest.raises(ValueError, match="no such run directory or checkpoint file: .*nope"):
        build_dataset(cfg.model_copy(update={"behaviour": [str(tmp_path / "nope")]}))
