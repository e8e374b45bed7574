"""Every learner the factory builds offers the interface the training loop uses (Learner)."""

from pathlib import Path

import pytest
import yaml

from mimic.learn.config import TrainConfig
from mimic.learn.learners import Learner, build_learner
from mimic.learn.networks import ValueFunction
from mimic.learn.policy import spec_for_run

CONFIGS = Path(__file__).parents[3] / "configs"
SMOKE = ["ppo", "trpo", "npg", "amp", "gail", "gaifo", "bc"]


@pytest.mark.parametrize("name", SMOKE)
def test_each_learner_is_a_learner(name):
    cfg = TrainConfig.model_validate(yaml.safe_load((CONFIGS / f"smoke_{name}.yaml").read_text()))
    spec, _ = spec_for_run(cfg)
    policy = spec.build()
    value = ValueFunction(spec.obs_dim, cfg.policy.value_hidden, cfg.policy.activation,
                          policy.obs_norm)  # fmt: skip
    learner = build_learner(cfg, policy, value)
    assert isinstance(learner, Learner)
    assert isinstance(learner.needs_rollouts, bool) and learner.needs_rollouts == (name != "bc")
    assert all(isinstance(k, str) for k in learner.info_keys)
    assert "policy" in learner.networks()
    learner.load_optimiser_states(learner.optimiser_states())
    learner.load_extra_state(learner.extra_state())


def test_an_object_without_the_interface_is_not_a_learner():
    class Half:
        needs_rollouts, info_keys = True, []

        def update(self, batch, generator):
            return {}

    assert not isinstance(Half(), Learner)
