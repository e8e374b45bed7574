"""Gymnasium environments of the MuJoCo humanoid imitating clips. `import mimic.envs`
registers them; make one with `gymnasium.make(ID, motion=NAME_OR_PATH, **options)`.

- mimic/HumanoidImitate-v0      DeepMimic tracking reward (HumanoidImitateEnv)
- mimic/HumanoidAMP-v0          AMP on one clip: amp_obs and expert transitions (HumanoidAMPEnv)
- mimic/HumanoidHeadingAMP-v0   AMP + target heading and speed (HumanoidHeadingAMPEnv)
- mimic/SimEnv-v0               a learned dynamics ensemble in place of MuJoCo (mimic.offline)

The three humanoid ids also make batched envs, N characters in one process (vector.py):
`gymnasium.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point", **options)`.

See README.md in this folder for the observation, action, physics, resets and info keys.
"""

from gymnasium.envs.registration import register, registry

from mimic.env_ids import AMP_ID, HEADING_AMP_ID, IMITATE_ID, SIM_ENV_ID
from mimic.envs.amp import HumanoidAMPEnv
from mimic.envs.amp_features import (
    amp_features_at_times,
    amp_features_from_observations,
    expert_amp_observations,
)
from mimic.envs.base import HumanoidEnv
from mimic.envs.heading import HumanoidHeadingAMPEnv
from mimic.envs.imitate import HumanoidImitateEnv

_ENTRY_POINTS = {
    IMITATE_ID: "mimic.envs.imitate:HumanoidImitateEnv",
    AMP_ID: "mimic.envs.amp:HumanoidAMPEnv",
    HEADING_AMP_ID: "mimic.envs.heading:HumanoidHeadingAMPEnv",
    SIM_ENV_ID: "mimic.offline.sim_env:SimEnv",  # a learned dynamics model (MILO)
}
# N characters in one process (vector.py): gymnasium.make_vec(ID, num_envs=N)
_VECTOR_ENTRY_POINTS = {
    IMITATE_ID: "mimic.envs.vector_tasks:ImitateVectorEnv",
    AMP_ID: "mimic.envs.vector_tasks:AMPVectorEnv",
    HEADING_AMP_ID: "mimic.envs.vector_tasks:HeadingAMPVectorEnv",
}
for _id, _entry in _ENTRY_POINTS.items():
    if _id not in registry:
        # The env ends episodes itself (horizon -> truncated), so no TimeLimit wrapper.
        register(id=_id, entry_point=_entry, vector_entry_point=_VECTOR_ENTRY_POINTS.get(_id))

__all__ = [
    "AMP_ID",
    "HEADING_AMP_ID",
    "IMITATE_ID",
    "HumanoidAMPEnv",
    "HumanoidEnv",
    "HumanoidHeadingAMPEnv",
    "HumanoidImitateEnv",
    "amp_features_at_times",
    "amp_features_from_observations",
    "expert_amp_observations",
]
