"""The ids of MimicLab's own envs, in one MuJoCo-free module: mimic.envs registers them with
Gymnasium, and the configs (which the API imports without the simulator) validate against them."""

IMITATE_ID = "mimic/HumanoidImitate-v0"
AMP_ID = "mimic/HumanoidAMP-v0"
HEADING_AMP_ID = "mimic/HumanoidHeadingAMP-v0"
AMP_ENV_IDS = (AMP_ID, HEADING_AMP_ID)
SIM_ENV_ID = "mimic/SimEnv-v0"  # a learned dynamics model as an env (MILO, mimic/offline)
