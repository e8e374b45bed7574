"""Behaviour datasets in the Farama Minari format: written, read back, readable by minari."""

import minari
import numpy as np
import pytest

from mimic.offline.dataset import OfflineDataset, load_dataset
from mimic.offline.minari_io import read_minari, write_minari


def test_round_trip_keeps_every_number(dataset_run, tmp_path):
    data = OfflineDataset.load(dataset_run.latest_checkpoint())
    path = write_minari(data, tmp_path / "m", "mimiclab/walk/test-v0")
    back = read_minari(path)
    assert back.env == data.env and back.sources == data.sources
    assert len(back.episodes) == len(data.episodes)
    for a, b in zip(data.episodes, back.episodes, strict=True):
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(a.fallen, b.fallen)
        assert (a.terminated, a.dtw_cost, a.source) == (b.terminated, b.dtw_cost, b.source)
    assert load_dataset(path).num_transitions == data.num_transitions  # a dir loads too


def test_minari_itself_reads_the_dataset_the_stage_wrote(dataset_run):
    ds = minari.MinariDataset(dataset_run.path / "minari")
    data = OfflineDataset.load(dataset_run.latest_checkpoint())
    assert ds.total_episodes == len(data.episodes) and ds.total_steps == data.num_transitions
    first = next(ds.iterate_episodes())
    np.testing.assert_array_equal(first.observations, data.episodes[0].obs)
    assert bool(first.terminations[-1]) == data.episodes[0].terminated
    assert bool(first.truncations[-1]) == (not data.episodes[0].terminated)


def test_an_existing_dataset_is_not_overwritten(dataset_run):
    data = OfflineDataset.load(dataset_run.latest_checkpoint())
    with pytest.raises(ValueError, match="already"):
        write_minari(data, dataset_run.path / "minari", "mimiclab/walk/again-v0")


def test_a_folder_that_is_no_minari_dataset_is_refused(tmp_path):
    with pytest.raises(ValueError, match="not a Minari dataset"):
        read_minari(tmp_path)
