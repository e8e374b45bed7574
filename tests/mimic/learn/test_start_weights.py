"""Failure-weighted reference state initialisation (mimic/learn/start_weights.py): the bin
weights follow the failures, the sampler's two paths agree with it on, a run resumes it."""

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from mimic.envs import IMITATE_ID
from mimic.learn.checkpoint import load_checkpoint
from mimic.learn.config import PolicyConfig, RolloutConfig, StartWeightingConfig, TrainConfig
from mimic.learn.policy import PolicySpec, probe_env
from mimic.learn.rollout import Sampler
from mimic.learn.start_weights import StartWeights, bins_for
from mimic.learn.train import TrainingStopped, reproducible, train
from mimic.runs.rundir import RunDir


def test_weights_move_toward_the_bin_falls_happen_in():
    # 4 bins of 10 steps; an episode is (start bin, end bin, failed, steps)
    w = StartWeights(StartWeightingConfig(uniform=0.1, decay=0.5), bins=4, steps_per_bin=10)
    np.testing.assert_array_equal(w.probabilities(), [0.25] * 4)  # nothing failed yet
    np.testing.assert_array_equal(w.steps_in_bins(3, 25), [10, 5, 0, 10])  # round the cycle
    # a fall in bin 2 after 25 steps from bin 0; a 40-step episode through every bin
    metrics = w.update([(0, 2, True, 25), (0, 0, False, 40)])
    # steps per bin [20, 20, 15, 10], one fall in bin 2: hazard 0.5·0 + 0.5·1/15
    np.testing.assert_allclose(w.hazard, [0.0, 0.0, 1 / 30, 0.0])
    np.testing.assert_allclose(w.probabilities(), [0.025, 0.025, 0.925, 0.025])
    assert metrics == {"start_failure_rate": 0.5, "start_weight_max": pytest.approx(0.925)}
    # now the falls are in bin 3 (5 steps there, 10 in bin 2): the weight shifts to bin 3;
    # bins 0 and 1 saw no steps and keep their hazard
    w.update([(2, 3, True, 15)])
    np.testing.assert_allclose(w.hazard, [0.0, 0.0, 1 / 60, 0.1])
    p = w.probabilities()
    assert p[3] > p[2] > p[0] == p[1] == pytest.approx(0.025)
    assert p.sum() == pytest.approx(1.0)
    before = w.hazard.copy()
    assert np.isnan(w.update([])["start_failure_rate"])  # no episode ended: nothing moves
    np.testing.assert_array_equal(w.hazard, before)
    with pytest.raises(ValueError, match="bin 4; the clip has 4"):
        w.update([(0, 4, True, 3)])


def test_state_round_trip_and_a_mismatch_is_refused():
    w = StartWeights(StartWeightingConfig(), bins=3, steps_per_bin=5)
    w.update([(0, 1, True, 8), (1, 1, False, 4)])
    fresh = StartWeights(StartWeightingConfig(), bins=3, steps_per_bin=5)
    fresh.load_state_dict(w.state_dict())
    np.testing.assert_array_equal(fresh.probabilities(), w.probabilities())
    with pytest.raises(ValueError, match="3 bins saved, this run has 5"):
        StartWeights(StartWeightingConfig(), bins=5, steps_per_bin=5).load_state_dict(
            w.state_dict()
        )


def test_bins_of_a_clip():
    assert bins_for(1.27, 1.0) == 1 and bins_for(10.0, 1.0) == 10 and bins_for(0.3, 1.0) == 1
    assert bins_for(1.27, 0.25) == 5


def test_config_is_off_by_default_and_checked():
    assert RolloutConfig().start_weighting is None
    doc = {"env": {"id": IMITATE_ID}, "rollout": {"start_weighting": {}}}
    cfg = TrainConfig.model_validate(doc)
    assert cfg.rollout.start_weighting == StartWeightingConfig(bin_s=1.0, uniform=0.1, decay=0.9)
    with pytest.raises(ValidationError, match="'Pendulum-v1' has none") as e:
        TrainConfig.model_validate({**doc, "env": {"id": "Pendulum-v1"}})
    assert e.value.errors()[0]["loc"] == ("rollout", "start_weighting")
    fixed = {"id": IMITATE_ID, "kwargs": {"reset_options": {"time": 0.2}}}
    with pytest.raises(ValidationError, match="fixes the start"):
        TrainConfig.model_validate({**doc, "env": fixed})
    for bad in ({"uniform": 1.5}, {"decay": 1.0}, {"bin_s": 0}, {"bins": 3}):
        with pytest.raises(ValidationError):
            TrainConfig.model_validate({**doc, "rollout": {"start_weighting": bad}})


KWARGS = {"horizon": 1.0}


def test_batched_and_per_env_samplers_agree_with_weighting_on():
    obs_dim, act_dim, scaling, _ = probe_env(IMITATE_ID, KWARGS, "none")
    torch.manual_seed(0)
    spec = PolicySpec.from_config(
        PolicyConfig(hidden=[16], init_std=0.3, init_output_scale=1.0), obs_dim, act_dim, scaling
    )
    policy = spec.build()
    weights = [0.05, 0.05, 0.8, 0.1]
    batches = {}
    for batched, workers in ((False, 0), (True, 0), (True, 2)):
        rollout = RolloutConfig(
            samples_per_iter=160, num_envs=4, num_workers=workers, batched_env=batched
        )
        with Sampler(IMITATE_ID, KWARGS, "none", 3, rollout, spec) as sampler:
            sampler.set_start_weights(weights)
            batches[batched, workers] = [sampler.collect(policy, k, 0.6) for k in range(2)]
    want = batches.pop((False, 0))
    starts = [s for b in want for s in b.episode_starts]
    assert len(starts) >= 8 and {b for b, *_ in starts} <= {0, 1, 2, 3}
    assert {e for _, e, *_ in starts} <= {0, 1, 2, 3}
    assert sum(b == 2 for b, *_ in starts) > len(starts) / 2  # most starts in the heavy bin
    for got in batches.values():
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g.obs, w.obs)
            np.testing.assert_array_equal(g.rewards, w.rewards)
            assert g.episode_starts == w.episode_starts


def _rows(path) -> list[dict]:
    return [reproducible(r) for r in RunDir(path).read_metrics()]


def test_smoke_run_with_weighting_resumes_exactly(tmp_path, config_doc):
    doc = config_doc("smoke_deepmimic.yaml")
    doc.update(iterations=4, checkpoint_every=10, eval_episodes=0)
    doc["env"]["kwargs"]["horizon"] = 0.6  # some episodes fall, some reach the horizon
    doc["rollout"].update(num_envs=3, start_weighting={"bin_s": 0.3, "decay": 0.5})

    def cfg(batched: bool, workers: int) -> TrainConfig:
        d = {**doc, "rollout": {**doc["rollout"], "batched_env": batched, "num_workers": workers}}
        return TrainConfig.model_validate(d)

    train(cfg(True, 0), RunDir(tmp_path / "whole"))
    with pytest.raises(TrainingStopped):  # after iteration 1, not a scheduled checkpoint
        calls = iter([False, True])
        train(cfg(False, 0), RunDir(tmp_path / "split"), should_stop=lambda: next(calls))
    stopped = load_checkpoint(RunDir(tmp_path / "split").latest_checkpoint())
    assert stopped["iteration"] == 1 and stopped["start_weights"]["bins"] == 4
    train(cfg(True, 2), RunDir(tmp_path / "split"))
    rows = _rows(tmp_path / "whole")
    assert rows == _rows(tmp_path / "split")
    rates = [r["start_failure_rate"] for r in rows]  # episodes end in every iteration
    assert all(0 < r < 1 for r in rates), rates
    assert rows[-1]["start_weight_max"] > 0.25  # failures differ by bin: no longer uniform
    saved = [load_checkpoint(RunDir(tmp_path / n).latest_checkpoint()) for n in ("whole", "split")]
    np.testing.assert_array_equal(*(s["start_weights"]["hazard"] for s in saved))
    assert saved[0]["start_weights"]["hazard"].max() > 0
