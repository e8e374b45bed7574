"""How much memory a training config needs at least, from its sizes alone (torch-free).

Counted, in bytes, each under the config field that sets it:
  networks   16 bytes per float32 parameter: the weight, its gradient and Adam's two moments
             (policy, value function, discriminator; biases included)
  batch      one iteration's samples, 4 bytes per number of (obs, next obs, action, AMP features),
             and one forward pass of the batch through the widest hidden layer
  replay     AMP's expert and agent buffers, 226 float32 per row
  episode    each humanoid env's running DTW: per step of ceil(horizon·control_hz) + 2, the
             frontier's row and column and both pose samples (15 joints × 3), float64, for
             every rollout env and the evaluation env
What is not counted (the interpreter, torch, MuJoCo's model and data, expert demonstrations)
only adds to it, so a config refused here cannot run within the limit.
"""

import math
import os

from mimic.env_ids import AMP_ID, HEADING_AMP_ID, IMITATE_ID
from mimic.learn.env_config import HumanoidOptions

MAX_JOB_MEMORY_VAR = "MIMICLAB_MAX_JOB_MEMORY_MB"
HUMANOID_JOINTS = 15  # humanoid3d's joints (mimic/characters/data), the DTW's pose samples
DEFAULT_MAX_JOB_MEMORY_MB = 8192
AMP_FEATURES = 226
# (observation, action) sizes of MimicLab's envs (mimic/envs/README.md); other envs count as 1
ENV_DIMS = {IMITATE_ID: (227, 28), AMP_ID: (226, 28), HEADING_AMP_ID: (229, 28)}
BYTES_PER_PARAMETER = 16


def max_job_memory_bytes() -> int:
    raw = os.environ.get(MAX_JOB_MEMORY_VAR)
    mb = float(raw) if raw else DEFAULT_MAX_JOB_MEMORY_MB
    return int(mb * 2**20)


def mlp_parameters(sizes: list[int]) -> int:
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=False))


def memory_estimate(cfg) -> dict[tuple[str, ...], int]:
    """Bytes a TrainConfig needs at least, keyed by the config field that sets them."""
    obs, act = ENV_DIMS.get(cfg.env.id, (1, 1))
    p, algo = cfg.policy, cfg.algo
    out: dict[tuple[str, ...], int] = {
        ("policy", "hidden"): BYTES_PER_PARAMETER * mlp_parameters([obs, *p.hidden, act]),
        ("policy", "value_hidden"): BYTES_PER_PARAMETER * mlp_parameters([obs, *p.value_hidden, 1]),
    }
    disc = getattr(algo, "disc", None)
    if disc is not None:
        disc_in = (
            AMP_FEATURES if algo.name == "amp" else obs + (act if algo.name == "gail" else obs)
        )
        out[("algo", "disc", "hidden")] = BYTES_PER_PARAMETER * mlp_parameters(
            [disc_in, *disc.hidden, 1]
        )
    if algo.name == "amp":
        out[("algo", "expert_buffer")] = 4 * AMP_FEATURES * algo.expert_buffer
        out[("algo", "agent_buffer")] = 4 * AMP_FEATURES * algo.agent_buffer
    if algo.name != "bc":
        row = 2 * obs + act + (AMP_FEATURES if algo.name == "amp" else 0)
        widest = max([*p.hidden, *p.value_hidden])
        out[("rollout", "samples_per_iter")] = 4 * cfg.rollout.samples_per_iter * (row + widest)
        if isinstance(cfg.env.kwargs, HumanoidOptions) and cfg.env.kwargs.episode_metrics:
            steps = math.ceil(cfg.env.kwargs.horizon * cfg.env.kwargs.control_hz) + 2
            per_step = 2 + 2 * HUMANOID_JOINTS * 3
            out[("env", "kwargs", "horizon")] = 8 * steps * per_step * (cfg.rollout.num_envs + 1)
    return out
