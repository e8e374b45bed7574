"""Which learner a TrainConfig asks for. Every learner offers the same small interface:
needs_rollouts, info_keys, update(batch, generator) -> metrics, networks(),
optimiser_states()/load_optimiser_states(), extra_state()/load_extra_state()."""

from mimic.learn.config import AMPConfig, BCConfig, GAILConfig, PPOConfig, TrainConfig, TRPOConfig
from mimic.learn.networks import GaussianPolicy, ValueFunction


def build_learner(cfg: TrainConfig, policy: GaussianPolicy, value: ValueFunction):
    algo = cfg.algo
    if isinstance(algo, AMPConfig):
        from mimic.learn.amp import AMP

        return AMP(policy, value, algo, cfg)
    if isinstance(algo, GAILConfig):
        from mimic.learn.gail import GAIL

        return GAIL(policy, value, algo, cfg)
    if isinstance(algo, PPOConfig):
        from mimic.learn.ppo import PPO

        return PPO(policy, value, algo)
    if isinstance(algo, TRPOConfig):
        from mimic.learn.trpo import TRPO

        return TRPO(policy, value, algo)
    if isinstance(algo, BCConfig):
        from mimic.learn.bc import BehaviourCloning

        return BehaviourCloning(policy, algo, cfg)
    raise TypeError(f"no learner for {type(algo).__name__}")
