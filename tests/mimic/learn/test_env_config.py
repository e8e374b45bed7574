"""The typed env section: per-id option models that match the envs, the id allow-list, size
bounds and the memory estimate, all at validation; config errors the run finds exit 2."""

import dataclasses
import inspect

import gymnasium as gym
import pytest
from pydantic import ValidationError

import mimic.envs
from mimic.envs.reset_options import ResetOptions
from mimic.envs.reward import IMITATION_WEIGHTS
from mimic.errors import ConfigError
from mimic.jobs.runner import run_job
from mimic.jobs.synthetic import SyntheticConfig
from mimic.learn.config import TrainConfig
from mimic.learn.env_config import (
    GYMNASIUM_IDS,
    OPTIONS,
    HeadingAMPOptions,
    HumanoidOptions,
    ImitateOptions,
    ResetOptionsModel,
    RewardWeights,
)
from mimic.learn.env_factory import make_env
from mimic.runs.context import EXIT_BAD_CONFIG
from mimic.runs.rundir import RunDir


def errors(doc: dict, model=TrainConfig) -> list[tuple[tuple, str]]:
    with pytest.raises(ValidationError) as e:
        model.model_validate(doc)
    return [(err["loc"], err["msg"]) for err in e.value.errors()]


def test_option_models_have_the_envs_own_defaults():
    assert set(OPTIONS) == {mimic.envs.IMITATE_ID, mimic.envs.AMP_ID, mimic.envs.HEADING_AMP_ID}
    base = inspect.signature(mimic.envs.HumanoidEnv.__init__).parameters
    for name, field in HumanoidOptions.model_fields.items():
        if name != "reset_options":
            assert field.default == base[name].default, name
    env_defaults = dataclasses.asdict(ResetOptions())
    del env_defaults["start_weights"]  # the learner's (rollout.start_weighting), not the env's
    assert ResetOptionsModel().model_dump() == env_defaults
    assert RewardWeights().model_dump() == IMITATION_WEIGHTS
    heading = HeadingAMPOptions()
    env = mimic.envs.HumanoidHeadingAMPEnv()
    assert heading.motion == env.motion.name and heading.episode_metrics == env.episode_metrics
    assert heading.reset_options.random_heading == env._default_reset.random_heading
    # every option of the envs is typed (nothing the env takes is left out but rendering)
    imitate = set(inspect.signature(mimic.envs.HumanoidImitateEnv.__init__).parameters)
    untyped = (imitate | set(base)) - set(ImitateOptions.model_fields) - {"self", "kwargs"}
    assert untyped == {"render_mode", "render_width", "render_height", "render_ghost"}


def test_gymnasium_ids_are_registered_continuous_tasks():
    for env_id in GYMNASIUM_IDS:
        assert env_id in gym.registry, env_id
    env = make_env("Pendulum-v1")
    assert isinstance(env.action_space, gym.spaces.Box)
    env.close()


def test_a_bad_option_is_located_at_its_field():
    doc = {"env": {"id": mimic.envs.IMITATE_ID, "kwargs": {"motion": "no_such_clip"}}}
    ((loc, msg),) = errors(doc)
    assert loc == ("env", "kwargs", "motion") and "no motion 'no_such_clip'" in msg
    doc["env"]["kwargs"] = {"reset_options": {"time": 1.0, "frame_index": 2}, "control_hz": 7}
    locs = {loc for loc, _ in errors(doc)}
    assert ("env", "kwargs") in locs or ("env", "kwargs", "reset_options") in locs
    doc["env"]["kwargs"] = {"style_weight": 1.0}  # gone: the style reward is the learner's
    assert errors(doc)[0][0] == ("env", "kwargs", "style_weight")
    doc = {"env": {"id": "Hopper-v5", "kwargs": {"xml_file": "/etc/passwd"}}}
    assert errors(doc)[0][0][:3] == ("env", "kwargs", "xml_file")


def test_only_allowed_ids_and_never_a_module_import(monkeypatch):
    for env_id in ("os:system", "NoSuchEnv-v9", "mimic.envs.base:HumanoidEnv"):
        ((loc, msg),) = errors({"env": {"id": env_id}})
        assert loc == ("env", "id") and "not allowed" in msg
        with pytest.raises(ConfigError, match="not allowed"):
            make_env(env_id)
    gym.register("TestOnly/Pendulum-v0", entry_point="gymnasium.envs.classic_control:PendulumEnv")
    assert errors({"env": {"id": "TestOnly/Pendulum-v0"}})[0][0] == ("env", "id")
    monkeypatch.setenv("MIMICLAB_EXTRA_ENV_IDS", "Other-v0, TestOnly/Pendulum-v0")
    cfg = TrainConfig.model_validate({"env": {"id": "TestOnly/Pendulum-v0"}})
    make_env(cfg.env.id, cfg.env.kwargs).close()


@pytest.mark.parametrize(
    "doc, loc",
    [
        ({"policy": {"hidden": [1_000_000_000]}}, ("policy", "hidden", 0)),
        ({"policy": {"hidden": [64] * 9}}, ("policy", "hidden")),
        ({"rollout": {"samples_per_iter": 10**12}}, ("rollout", "samples_per_iter")),
        ({"rollout": {"num_envs": 10**6}}, ("rollout", "num_envs")),
        ({"torch_threads": 10**6}, ("torch_threads",)),
        ({"iterations": 10**30}, ("iterations",)),
        ({"seed": 2**64}, ("seed",)),
        ({"algo": {"name": "ppo", "minibatch_size": 10**9}}, ("algo", "ppo", "minibatch_size")),
    ],
)
def test_sizes_have_upper_bounds(doc, loc):
    assert loc in [err_loc for err_loc, _ in errors(doc)]


def test_synthetic_sizes_have_upper_bounds():
    assert errors({"rows": 1_000_000, "dim": 4096}, SyntheticConfig)[0][0] == ("rows",)
    assert errors({"batch": 10**12}, SyntheticConfig)[0][0] == ("batch",)


def test_memory_estimate_refuses_what_cannot_fit(monkeypatch):
    wide = {"policy": {"hidden": [16384] * 8}}  # each width allowed, together 28 GiB
    ((loc, msg),) = errors(wide)
    assert loc == ("policy", "hidden") and "needs at least 28." in msg and "8.00 GiB" in msg
    amp = {"env": {"id": mimic.envs.AMP_ID}, "algo": {"name": "amp", "expert_buffer": 10**7}}
    ((loc, msg),) = errors(amp)
    assert loc == ("algo", "expert_buffer")
    # 1,025 envs' running DTWs of an hour each: 108,002 steps × 736 bytes, 76 GiB
    long = {"env": {"id": mimic.envs.IMITATE_ID, "kwargs": {"horizon": 3600}},
            "rollout": {"num_envs": 1024, "samples_per_iter": 4096}}  # fmt: skip
    assert errors(long)[0][0] == ("env", "kwargs", "horizon")
    TrainConfig.model_validate({**long, "env": {**long["env"], "kwargs": {"horizon": 3600,
                                "episode_metrics": False}}})  # fmt: skip
    monkeypatch.setenv("MIMICLAB_MAX_JOB_MEMORY_MB", "100000")
    TrainConfig.model_validate(wide)
    monkeypatch.setenv("MIMICLAB_MAX_JOB_MEMORY_MB", "10")
    ((loc, msg),) = errors({})  # the default config needs ~34 MB: networks and one batch
    assert "above the limit of 0.01 GiB" in msg


def test_amp_needs_an_amp_env():
    ((loc, msg),) = errors({"env": {"id": mimic.envs.IMITATE_ID}, "algo": {"name": "amp"}})
    assert loc == ("env", "id") and "mimic/HumanoidAMP-v0" in msg


def test_an_option_the_run_refuses_exits_with_the_bad_config_status(tmp_path, capsys):
    doc = {
        "env": {"id": mimic.envs.IMITATE_ID, "kwargs": {"fall_bodies": ["no_such_body"]}},
        "iterations": 1,
    }
    run = RunDir(tmp_path)
    run.write_job("train", TrainConfig.model_validate(doc).model_dump(mode="json"))
    assert run_job(tmp_path) == EXIT_BAD_CONFIG and run.read_result() is None
    out = capsys.readouterr().out
    assert "config error in env.kwargs:" in out and "no_such_body" in out


def test_a_stored_config_without_contact_settings_keeps_the_soft_contact_it_ran_on():
    from mimic.characters.mjcf import SOFT_SOLIMP, SOFT_SOLREF
    from mimic.learn.config import STORED_CONFIG, TrainConfig

    old = {"env": {"id": "mimic/HumanoidImitate-v0", "kwargs": {"motion": "walk"}}}
    stored = TrainConfig.model_validate(old, context=STORED_CONFIG).env.kwargs
    assert (stored.contact_solref, stored.contact_solimp) == (SOFT_SOLREF, SOFT_SOLIMP)
    new = TrainConfig.model_validate(old).env.kwargs
    assert new.contact_solref is None  # the env's default: (2 × timestep, 1)
    # a run's own config, read back, keeps what it ran on
    again = TrainConfig.model_validate(
        TrainConfig.model_validate(old).model_dump(), context=STORED_CONFIG
    )
    assert again.env.kwargs.contact_solref is None


def test_a_contact_time_constant_below_two_physics_steps_is_refused_at_its_field():
    from pydantic import ValidationError

    from mimic.learn.config import TrainConfig

    bad = {"env": {"id": "mimic/HumanoidImitate-v0", "kwargs": {"contact_solref": [0.001, 1]}}}
    with pytest.raises(ValidationError) as e:
        TrainConfig.model_validate(bad)
    assert e.value.errors()[0]["loc"][:3] == ("env", "kwargs", "contact_solref")
