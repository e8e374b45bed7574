"""Reference-typed config fields (mimic/references.py): the walker finds, in the real job
configs, exactly the fields that name an artifact (a motion, a policy, an earlier job's output)
and nothing else, whatever shape the other strings have; the markers change no validation."""

import types
from pathlib import Path
from typing import Annotated, Union, get_args, get_origin

import pytest
import yaml
from pydantic import BaseModel

from mimic.env_ids import AMP_ID, HEADING_AMP_ID, IMITATE_ID
from mimic.jobs import job_kinds
from mimic.learn.config import EvaluateConfig, TrainConfig
from mimic.offline.config import BCStageConfig, DatasetConfig, DynamicsConfig, MiloConfig
from mimic.references import JobOutput, MotionRef, PolicyRef, Reference, reference_fields

CONFIGS = Path(__file__).parents[2] / "configs"
BEHAVIOUR = JobOutput(kind="train", checkpoints_within="iterations")
TRAIN_REFS = {("env", "kwargs", "motion"), ("warm_start", "policy"), ("algo", "expert", "path")}


def found(model, config) -> dict[tuple, tuple]:
    out = {}
    for loc, value, ref in reference_fields(model, config):
        assert loc not in out, f"{loc} found twice"
        out[loc] = (value, ref)
    return out


def test_a_train_config_s_motion_and_warm_start_policy_and_nothing_else():
    config = {
        "env": {
            "id": IMITATE_ID,
            "kwargs": {
                "motion": "upload:my_walk",
                "fall_bodies": ["job:1", "secret.txt"],  # body names, whatever they look like
                "reset_options": {"time": 0.5},
                "reward_weights": {"pose": 1.0},
            },
            "action_scaling": "none",
        },
        "algo": {"name": "ppo", "gamma": 0.9},
        "policy": {"hidden": [8], "activation": "tanh"},
        "rollout": {"num_envs": 2, "start_weighting": {"bin_s": 1.0}},
        "warm_start": {"policy": "policy:walk", "critic_iterations": 3},
        "device": "cpu",
    }
    assert found(TrainConfig, config) == {
        ("env", "kwargs", "motion"): ("upload:my_walk", MotionRef()),
        ("warm_start", "policy"): ("policy:walk", PolicyRef()),
    }


@pytest.mark.parametrize("env_id", [IMITATE_ID, AMP_ID, HEADING_AMP_ID])
def test_every_humanoid_env_s_motion_is_a_motion_reference(env_id):
    config = {"env": {"id": env_id, "kwargs": {"motion": "walk"}}}
    assert found(TrainConfig, config) == {("env", "kwargs", "motion"): ("walk", MotionRef())}


def test_the_algo_union_is_walked_as_the_member_its_name_names():
    expert = {"source": "checkpoint", "path": "job:7"}
    for name in ("bc", "gail", "gaifo"):
        config = {"algo": {"name": name, "expert": expert}}
        assert found(TrainConfig, config) == {("algo", "expert", "path"): ("job:7", PolicyRef())}
    # PPO has no expert, a name no learner has and a missing name pick no member: the model
    # reports those
    for algo in ({"name": "ppo", "expert": expert}, {"name": "nosuch", "expert": expert},
                 {"expert": expert}):  # fmt: skip
        assert found(TrainConfig, {"algo": algo}) == {}


def test_absent_null_and_misshapen_values_yield_nothing():
    assert found(TrainConfig, {}) == {}  # defaults ("walk") are no submitted reference
    assert found(TrainConfig, {"warm_start": None, "algo": {"name": "bc", "expert": None}}) == {}
    assert found(TrainConfig, {"env": "walk", "warm_start": {"policy": 5}}) == {}
    assert found(EvaluateConfig, {"source": ["policy:walk"], "name": "job:1"}) == {}
    assert found(TrainConfig, "not a dict") == {}


def test_the_offline_stages_inputs_are_outputs_of_the_kinds_they_need():
    assert found(DatasetConfig, {"behaviour": "job:3", "iterations": [1, 2]}) == {
        ("behaviour",): ("job:3", BEHAVIOUR)
    }
    listed = {"behaviour": ["job:3", "policy:walk", "runs/a", 5], "cost_band": [0, 1]}
    assert found(DatasetConfig, listed) == {
        ("behaviour", 0): ("job:3", BEHAVIOUR),
        ("behaviour", 1): ("policy:walk", BEHAVIOUR),
        ("behaviour", 2): ("runs/a", BEHAVIOUR),
    }
    dataset = JobOutput(kind="dataset")
    assert found(DynamicsConfig, {"dataset": "job:4", "hidden": [8]}) == {
        ("dataset",): ("job:4", dataset)
    }
    milo = {"dataset": "job:4", "dynamics": "job:5", "algo": {"name": "npg"},
            "expert": {"trajectories": 2}, "discriminator": {"kind": "neural"}}  # fmt: skip
    assert found(MiloConfig, milo) == {
        ("dataset",): ("job:4", dataset),
        ("dynamics",): ("job:5", JobOutput(kind="dynamics")),
    }
    assert found(BCStageConfig, {"dataset": "d.pt", "policy": {"hidden": [8]}}) == {
        ("dataset",): ("d.pt", dataset)
    }


def test_the_other_kinds_sources_and_motions():
    kinds = {k: v.config_model for k, v in job_kinds().items()}
    assert found(kinds["render"], {"motion": "upload:m", "seconds": 1}) == {
        ("motion",): ("upload:m", MotionRef())
    }
    for kind in ("play", "evaluate"):
        assert found(kinds[kind], {"source": "checkpoint:ab", "name": "policy:x"}) == {
            ("source",): ("checkpoint:ab", PolicyRef())
        }
    assert found(kinds["synthetic"], {"steps": 3, "seed": 1}) == {}


def test_the_shipped_configs_name_only_their_motions_and_stage_inputs():
    """configs/*.yaml: a train config's references are its motion (and a warm start's or an
    expert's policy); a study's stages' are their inputs."""
    for path in sorted(CONFIGS.glob("*.yaml")):
        doc = yaml.safe_load(path.read_text())
        if "stages" in doc:
            for stage in doc["stages"]:
                model = job_kinds()[stage["kind"]].config_model
                inputs = {"behaviour", "dataset", "dynamics"}
                for loc, _, ref in reference_fields(model, stage["config"]):
                    assert loc[0] in inputs and isinstance(ref, JobOutput), (path.name, loc)
            continue
        locs = {loc for loc, _, _ in reference_fields(TrainConfig, doc)}
        assert locs <= TRAIN_REFS, path.name
        if "motion" in doc.get("env", {}).get("kwargs", {}):
            assert ("env", "kwargs", "motion") in locs, path.name


def _string_leaves(tp, loc: str, marked: bool, seen: set):
    """(dotted field path, marked?) of every string a config model can hold."""
    while get_origin(tp) is Annotated:
        tp, *metadata = get_args(tp)
        marked = marked or any(isinstance(m, Reference) for m in metadata)
    if get_origin(tp) in (Union, types.UnionType, list, tuple, dict):
        for arg in get_args(tp):
            if arg is not Ellipsis:
                yield from _string_leaves(arg, loc, marked, seen)
    elif isinstance(tp, type) and issubclass(tp, BaseModel) and (tp, loc) not in seen:
        seen.add((tp, loc))
        for name, info in tp.model_fields.items():
            here = marked or any(isinstance(m, Reference) for m in info.metadata)
            yield from _string_leaves(info.annotation, f"{loc}.{name}", here, seen)
    elif tp is str:
        yield loc, marked


# strings of a job config that name no file: an allow-listed env id, body names of the
# character, a clip or record name (a file name of the run directory, without a folder)
NOT_FILES = {"train.env.id", "train.env.kwargs.fall_bodies", "play.name", "evaluate.name"}


def test_every_string_field_is_reference_typed_or_names_no_file():
    """The API judges paths in the reference-typed fields only (backend/references.py): a
    new string field is either typed or known to name no file."""
    leaves = {}
    for name, kind in job_kinds().items():
        for loc, marked in _string_leaves(kind.config_model, name, False, set()):
            leaves[loc] = leaves.get(loc, False) or marked
    unmarked = {loc for loc, marked in leaves.items() if not marked}
    assert unmarked == NOT_FILES
    assert {loc for loc, marked in leaves.items() if marked} == {
        "render.motion", "play.source", "train.env.kwargs.motion", "train.algo.expert.path",
        "train.warm_start.policy", "evaluate.source", "dataset.behaviour", "dynamics.dataset",
        "milo.dataset", "milo.dynamics", "bc.dataset",
    }  # fmt: skip


def test_job_outputs_name_real_kinds_and_bands():
    kinds, checked = job_kinds(), []
    for kind in kinds.values():
        model = kind.config_model
        for name, info in model.model_fields.items():
            metadata = [*info.metadata]
            for tp in get_args(info.annotation):
                metadata += getattr(tp, "__metadata__", ())
            for ref in {m for m in metadata if isinstance(m, JobOutput)}:
                assert ref.kind in kinds
                assert ref.checkpoints_within in (None, *model.model_fields)
                checked.append(f"{kind.name}.{name}")
    assert sorted(checked) == [
        "bc.dataset", "dataset.behaviour", "dynamics.dataset", "milo.dataset", "milo.dynamics"
    ]  # fmt: skip


def test_the_markers_keep_the_fields_validation():
    with pytest.raises(ValueError, match="no motion"):
        TrainConfig.model_validate({"env": {"id": IMITATE_ID, "kwargs": {"motion": "nosuch"}}})
    with pytest.raises(ValueError, match="at most 4096"):
        TrainConfig.model_validate({"warm_start": {"policy": "a" * 4097}})
    with pytest.raises(ValueError, match="neither a run directory nor a checkpoint"):
        EvaluateConfig.model_validate({"source": "no/such/run"})
    assert DatasetConfig.model_validate({"behaviour": ["a", "b"]}).behaviour == ["a", "b"]
