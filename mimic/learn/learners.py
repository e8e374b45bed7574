"""Which learner a TrainConfig asks for, built with its own config and its demonstrations.

Every learner offers the same small interface: needs_rollouts, info_keys,
update(batch, generator) -> metrics, networks(), optimiser_states()/load_optimiser_states(),
extra_state()/load_extra_state(). The learners never see the TrainConfig: this factory hands
AMP the expert transitions of the env's clip, and GAIL and BC their demonstrations.
"""

import numpy as np

from mimic.errors import ConfigError
from mimic.learn.config import AMPConfig, BCConfig, GAILConfig, PPOConfig, TrainConfig, TRPOConfig
from mimic.learn.networks import GaussianPolicy, ValueFunction


def demonstrations(cfg: TrainConfig) -> dict[str, np.ndarray]:
    """(obs, actions, next_obs) of the config's expert, in the policy's action units."""
    from mimic.learn.expert import load_expert_data

    env = cfg.env
    try:
        return load_expert_data(cfg.algo.expert, env.id, env.kwargs, env.action_scaling, cfg.seed)
    except ConfigError:
        raise
    except (ValueError, OSError) as e:
        raise ConfigError("algo.expert", str(e)) from None


def build_learner(cfg: TrainConfig, policy: GaussianPolicy, value: ValueFunction):
    algo = cfg.algo
    if isinstance(algo, AMPConfig):
        from mimic.learn.amp import AMP
        from mimic.learn.env_factory import expert_transitions

        return AMP(policy, value, algo, expert_transitions(cfg.env.id, cfg.env.kwargs), cfg.seed)
    if isinstance(algo, GAILConfig | BCConfig):
        data = demonstrations(cfg)
        try:
            if isinstance(algo, GAILConfig):
                from mimic.learn.gail import GAIL

                return GAIL(policy, value, algo, data)
            from mimic.learn.bc import BehaviourCloning

            return BehaviourCloning(policy, algo, data)
        except ValueError as e:  # demonstrations that do not fit the env
            raise ConfigError("algo.expert", str(e)) from None
    if isinstance(algo, PPOConfig):
        from mimic.learn.ppo import PPO

        return PPO(policy, value, algo)
    if isinstance(algo, TRPOConfig):
        from mimic.learn.trpo import TRPO

        return TRPO(policy, value, algo)
    raise TypeError(f"no learner for {type(algo).__name__}")
