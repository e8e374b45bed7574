"""The offline kinds' sizes are bounded like the training config's: each of the adversarial
probe's values is refused at its field, and a dataset that cannot fit the job memory
limit is refused before it is built."""

import pytest
from pydantic import ValidationError

from mimic.jobs import validate_config

DATASET = {"behaviour": "policies/walk.pt"}
STAGE = {"dataset": "d.pt"}
MILO = {"dataset": "d.pt", "dynamics": "e.pt"}


@pytest.mark.parametrize(
    ("kind", "config", "loc"),
    [
        ("dynamics", {**STAGE, "hidden": [10**9]}, ("hidden", 0)),
        ("dynamics", {**STAGE, "torch_threads": 10**6}, ("torch_threads",)),
        ("dataset", {**DATASET, "transitions": 10**15}, ("transitions",)),
        ("milo", {**MILO, "num_envs": 10**6}, ("num_envs",)),
        ("bc", {**STAGE, "seed": 10**30}, ("seed",)),
        ("milo", {**MILO, "discriminator": {"hidden": [10**9]}}, ("discriminator", "hidden", 0)),
    ],
)
def test_the_probes_sizes_are_refused_at_their_fields(kind, config, loc):
    with pytest.raises(ValidationError) as e:
        validate_config(kind, config)
    assert e.value.errors()[0]["loc"][: len(loc)] == loc


def test_a_dataset_over_the_job_memory_limit_is_refused(monkeypatch):
    monkeypatch.setenv("MIMICLAB_MAX_JOB_MEMORY_MB", "100")
    with pytest.raises(ValidationError) as e:
        validate_config("dataset", {**DATASET, "transitions": 1_000_000})
    err = e.value.errors()[0]
    assert err["loc"] == ("transitions",) and "job memory limit of 100 MiB" in err["msg"]
    validate_config("dataset", {**DATASET, "transitions": 50_000})  # 97 MiB: fits
