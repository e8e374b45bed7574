"""A warm start begins a fresh run from a trained policy: the actor is that policy, it stays
fixed while the new critic fits, and then trains; a policy of another shape is refused."""

import pytest
import torch
from pydantic import ValidationError

from mimic.errors import ConfigError
from mimic.learn.config import TrainConfig
from mimic.learn.policy import load_policy
from mimic.learn.train import train
from mimic.runs.rundir import RunDir


def _cfg(**extra) -> dict:
    doc = {
        "env": {"id": "InvertedPendulum-v5"},
        "algo": {"name": "ppo", "gamma": 0.99, "epochs": 2, "minibatch_size": 64, "actor_lr": 3e-3},
        "policy": {"hidden": [16], "value_hidden": [16], "init_std": 0.5, "learn_std": True},
        "rollout": {"samples_per_iter": 256, "num_envs": 2},
        "iterations": 3,
        "checkpoint_every": 1,
        "eval_episodes": 0,
    }
    doc.update(extra)
    return doc


def _actor(source) -> dict[str, torch.Tensor]:
    return load_policy(source)[1].state_dict()


def _weights(state: dict) -> dict:
    """The network's parameters, without the normaliser (which goes on counting)."""
    return {k: v for k, v in state.items() if not k.startswith("obs_norm.")}


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_actor_starts_from_the_policy_and_waits_for_the_critic(tmp_path):
    train(TrainConfig.model_validate(_cfg(seed=1)), RunDir(tmp_path / "source"))
    source = _actor(tmp_path / "source")
    warm = {"policy": str(tmp_path / "source"), "critic_iterations": 2}
    cfg = TrainConfig.model_validate(_cfg(seed=2, warm_start=warm))
    run = RunDir(tmp_path / "warm")
    train(cfg, run)
    ckpts = sorted(run.checkpoints.glob("ckpt_*.pt"))
    after_frozen = _actor(ckpts[1])  # iteration 1: the last with the actor fixed
    assert _same(_weights(after_frozen), _weights(source))
    assert not _same(_weights(_actor(ckpts[2])), _weights(source))  # iteration 2 trains it
    counts = [source["obs_norm.count"], _actor(ckpts[0])["obs_norm.count"]]
    assert counts[1] > counts[0] > 0  # the normaliser continues from the source's
    rows = run.read_metrics()
    assert [r["actor_frozen"] for r in rows] == [1.0, 1.0, 0.0]
    assert "kl" not in rows[0] and "kl" in rows[2]
    first_value = torch.load(ckpts[0], weights_only=False)["networks"]["value"]
    last_value = torch.load(ckpts[1], weights_only=False)["networks"]["value"]
    assert not _same(first_value, last_value)  # the critic fits meanwhile


def test_a_resumed_warm_run_keeps_its_own_weights(tmp_path):
    train(TrainConfig.model_validate(_cfg(seed=1)), RunDir(tmp_path / "source"))
    warm = {"policy": str(tmp_path / "source"), "critic_iterations": 0}
    cfg = TrainConfig.model_validate(_cfg(seed=2, warm_start=warm))
    train(cfg, RunDir(tmp_path / "warm"))
    trained = _actor(tmp_path / "warm")
    longer = TrainConfig.model_validate(_cfg(seed=2, warm_start=warm, iterations=4))
    train(longer, RunDir(tmp_path / "warm"))
    resumed_first = torch.load(RunDir(tmp_path / "warm").checkpoint_path(2), weights_only=False)[
        "networks"
    ]["policy"]
    assert _same(resumed_first, trained)  # not overwritten by the source on resume
    assert not _same(_actor(tmp_path / "warm"), _actor(tmp_path / "source"))


def test_a_policy_of_another_shape_is_refused(tmp_path):
    other = _cfg(seed=1)
    other["policy"] = {**other["policy"], "hidden": [8]}
    train(TrainConfig.model_validate(other), RunDir(tmp_path / "source"))
    cfg = TrainConfig.model_validate(_cfg(warm_start={"policy": str(tmp_path / "source")}))
    with pytest.raises(ConfigError) as err:
        train(cfg, RunDir(tmp_path / "warm"))
    assert err.value.field == "warm_start.policy"
    assert "hidden" in err.value.message
    assert not (tmp_path / "warm" / "checkpoints" / "latest").exists()


def test_a_missing_policy_and_a_non_ppo_learner_are_refused_at_validation(tmp_path):
    with pytest.raises(ValidationError) as err:
        TrainConfig.model_validate(_cfg(warm_start={"policy": str(tmp_path / "nope.pt")}))
    assert err.value.errors()[0]["loc"] == ("warm_start", "policy")
    assert "nope.pt" in str(err.value)
    (tmp_path / "p.pt").write_bytes(b"x")
    trpo = _cfg(warm_start={"policy": str(tmp_path / "p.pt")})
    trpo["algo"] = {"name": "trpo"}
    with pytest.raises(ValidationError) as err:
        TrainConfig.model_validate(trpo)
    assert err.value.errors()[0]["loc"] == ("warm_start",)
    assert "'trpo' is not PPO-based" in str(err.value)


def test_its_checkpoints_and_exports_load_once_the_source_is_gone(tmp_path):
    import shutil

    from mimic.learn.shipped import export_policy

    train(TrainConfig.model_validate(_cfg(seed=1)), RunDir(tmp_path / "source"))
    warm = {"policy": str(tmp_path / "source"), "critic_iterations": 1}
    train(TrainConfig.model_validate(_cfg(seed=2, warm_start=warm)), RunDir(tmp_path / "warm"))
    export_policy(tmp_path / "warm", tmp_path / "warm.pt", eval_episodes=0)
    shutil.rmtree(tmp_path / "source")  # e.g. a shipped file replaced, a run directory lost
    for source in (tmp_path / "warm", tmp_path / "warm.pt"):
        cfg, _, _ = load_policy(source)
        assert cfg.warm_start.policy == str(tmp_path / "source")  # where it came from
    with pytest.raises(ValidationError):  # a new run still needs the file
        TrainConfig.model_validate(_cfg(warm_start=warm))


def test_the_lineage_and_totals_follow_the_policy_from_run_to_run(tmp_path):
    import hashlib

    from mimic.learn.shipped import export_policy

    train(TrainConfig.model_validate(_cfg(seed=1)), RunDir(tmp_path / "a"))
    first = export_policy(tmp_path / "a", tmp_path / "a.pt", eval_episodes=0)
    assert first["lineage"] == [] and first["samples_total"] == first["samples"]
    warm = {"policy": str(tmp_path / "a.pt"), "critic_iterations": 1}
    train(TrainConfig.model_validate(_cfg(seed=2, warm_start=warm)), RunDir(tmp_path / "b"))
    # b is resumed once: its lineage travels in its checkpoints
    longer = _cfg(seed=2, warm_start=warm, iterations=4)
    train(TrainConfig.model_validate(longer), RunDir(tmp_path / "b"))
    second = export_policy(tmp_path / "b", tmp_path / "b.pt", eval_episodes=0)
    (parent,) = second["lineage"]
    assert parent["source"] == str(tmp_path / "a.pt")
    assert parent["sha256"] == hashlib.sha256((tmp_path / "a.pt").read_bytes()).hexdigest()
    assert parent["samples"] == first["samples"] and parent["iterations"] == 3
    assert second["samples_total"] == second["samples"] + first["samples"]
    assert second["wall_time_total_s"] >= second["wall_time_s"] + first["wall_time_s"] - 0.2
    # from a checkpoint of b: b's ancestors, then b itself
    ckpt = RunDir(tmp_path / "b").latest_checkpoint()
    third_cfg = _cfg(seed=3, warm_start={"policy": str(ckpt), "critic_iterations": 0}, iterations=1)
    train(TrainConfig.model_validate(third_cfg), RunDir(tmp_path / "c"))
    third = export_policy(tmp_path / "c", tmp_path / "c.pt", eval_episodes=0)
    assert [a["source"] for a in third["lineage"]] == [str(tmp_path / "a.pt"), str(ckpt)]
    assert third["lineage"][1]["samples"] == second["samples"]
    assert third["samples_total"] == third["samples"] + second["samples_total"]
