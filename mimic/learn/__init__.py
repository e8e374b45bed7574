"""Learners in PyTorch: PPO (DeepMimic), NPG/TRPO, AMP, GAIL/GAIfO, behaviour cloning.

`mimic.learn.config` holds the pydantic configs and imports neither torch nor MuJoCo (the
API publishes their schema); `mimic.learn.train.train` runs a config into a run directory.
"""
