"""Training and evaluation configurations: one pydantic model per algorithm.

This module imports neither torch nor MuJoCo, so the API can validate submissions and
publish the JSON schema. Defaults follow the original DeepMimic/AMP agents
(docs/deepmimic-reference.md, PPO and AMP) where that makes sense for any task; every
deliberate deviation is written next to its field:

* Adam instead of TensorFlow's momentum SGD for actor, critic and discriminator. The
  original step sizes (actor 2e-6, critic 5e-4, discriminator 1e-5 with momentum 0.9)
  belong to SGD with gradients averaged over 16 MPI workers; Adam's per-parameter scaling
  makes those numbers meaningless, so the Adam step sizes below are our own choices.
* The critic regresses TD(λ) targets directly (DeepMimic-2018 trained it in a value space
  normalised by a fixed mean/std of 10; HEAD does it directly too).
* For Gymnasium tasks the policy acts in [-1, 1] mapped linearly onto the env's action
  box (env.action_scaling "box"); MimicLab's envs take DeepMimic's normalised actions
  directly ("none"). The bound loss keeps the mean inside the policy's bounds either way.
"""

from pathlib import Path
from typing import Annotated, Literal

from pydantic import (
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from mimic.env_ids import AMP_ENV_IDS
from mimic.errors import field_error
from mimic.learn.env_config import STORED, EnvConfig, HumanoidOptions
from mimic.learn.memory import MAX_JOB_MEMORY_VAR, max_job_memory_bytes, memory_estimate
from mimic.references import PolicyReference
from mimic.strict_config import StrictModel as _Strict

# Upper bounds on sizes: far above what a run on one machine uses (DeepMimic: 4096 samples per
# iteration, 1024-512 layers, 16 workers), low enough that no single field exhausts a machine.
MAX_LAYERS, MAX_WIDTH = 8, 16_384
MAX_SAMPLES = 1 << 20
MAX_SEED = 2**32 - 1
Hidden = Annotated[
    list[Annotated[int, Field(ge=1, le=MAX_WIDTH)]], Field(min_length=1, max_length=MAX_LAYERS)
]


# validation context of a config read back from a checkpoint or policy file (STORED_CONFIG)
STORED_CONFIG = {STORED: True}


def existing_source(value: str) -> str:
    """A run directory with a checkpoint, or a file (checked here; its content at run time)."""
    path = Path(value)
    try:
        if path.is_dir():
            if not (path / "checkpoints" / "latest").is_file():
                raise ValueError(f"{value}: run directory has no checkpoint (checkpoints/latest)")
        elif not path.is_file():
            raise ValueError(f"{value}: neither a run directory nor a checkpoint file")
    except OSError as e:  # a name the file system cannot look up (too long, say)
        raise ValueError(
            f"{value[:200]}: not a path that can be looked up ({e.strerror})"
        ) from None
    return value


class PolicyConfig(_Strict):
    hidden: Hidden = Field([1024, 512], description="actor hidden layer sizes")
    value_hidden: Hidden = Field([1024, 512], description="critic hidden sizes")
    activation: Literal["relu", "tanh"] = "relu"
    init_std: float = Field(0.05, gt=0, le=100, description="action std, in `std_units`")
    learn_std: bool = Field(False, description="DeepMimic keeps the std fixed")
    init_output_scale: float = Field(
        0.01, gt=0, le=100, description="policy mean layer initialised U[-s, s], in `std_units`"
    )
    std_units: Literal["policy", "deepmimic"] = Field(
        "policy",
        description="units of init_std and init_output_scale: the policy's normalised action "
        "box, or DeepMimic's normalised action units of a humanoid env (σ = π per exp-map "
        "component, 2·range per hinge), converted per dimension from the env's own units",
    )
    obs_norm_samples: int = Field(
        1_000_000,
        ge=0,
        le=10**15,
        description="observation normaliser stops updating after this many",
    )
    obs_norm_std_floor: float = Field(0.02, gt=0, le=1e6)


class ExplorationConfig(_Strict):
    """DeepMimic's exploration rate: each step is stochastic with probability `rate`,
    annealed linearly from `rate_begin` to `rate_end` over `anneal_samples`; otherwise the
    mean action is taken and the sample is left out of the policy gradient."""

    rate_begin: float = Field(1.0, ge=0, le=1)
    rate_end: float = Field(1.0, ge=0, le=1)
    anneal_samples: float = Field(64e6, gt=0, le=1e15)

    def rate(self, samples: float) -> float:
        frac = min(samples / self.anneal_samples, 1.0)
        return self.rate_begin + (self.rate_end - self.rate_begin) * frac


class StartWeightingConfig(_Strict):
    """Failure-weighted reference state initialisation (BeyondMimic's adaptive sampling): the
    clip is cut into equal bins of about `bin_s`; each iteration's episodes update, per bin, a
    moving average h_b of its hazard (falls in the bin, or strays past pose_termination, per
    step spent in it), and the next iteration's random starts pick bin b with probability
    uniform/B + (1 − uniform)·h_b/Σh (uniform while no bin has failed), then a time in it."""

    bin_s: float = Field(1.0, gt=0, le=3600, description="bin length (s), rounded to whole bins")
    uniform: float = Field(0.1, ge=0, le=1, description="share of starts drawn uniformly")
    decay: float = Field(
        0.9,
        ge=0,
        lt=1,
        description="h_b ← decay·h_b + (1 − decay)·the bin's falls per step this iteration "
        "(BeyondMimic averages per env step with α 0.001 over 4096 envs)",
    )


class RolloutConfig(_Strict):
    samples_per_iter: int = Field(
        4096, ge=1, le=MAX_SAMPLES, description="samples per iteration, all envs"
    )
    num_envs: int = Field(
        8, ge=1, le=1024, description="parallel env copies (each with its own seed)"
    )
    num_workers: int = Field(
        0, ge=0, le=256, description="worker processes for the envs; 0 steps them in this process"
    )
    batched_env: bool = Field(
        True,
        description="humanoid envs: step each group's slots as the rows of one batched env "
        "(mimic/envs/vector.py; the same samples as one env per slot, faster)",
    )
    env_threads: int = Field(
        0,
        ge=0,
        le=256,
        description="MuJoCo threads of each group's batched env, its caller's included "
        "(0: the CPUs shared out over the groups; never more than the CPUs)",
    )
    finish_episodes: bool = Field(
        False,
        description="keep stepping each env past its share until its episode ends "
        "(DeepMimic trains on whole episodes); otherwise the last step is a truncation",
    )
    max_episode_steps_cap: int = Field(
        2000,
        ge=1,
        le=100_000,
        description="with finish_episodes, at most this many extra steps per env",
    )
    exploration: ExplorationConfig = Field(default_factory=ExplorationConfig)
    start_weighting: StartWeightingConfig | None = Field(
        None,
        description="humanoid envs: draw random starts by the failure rates of the clip's bins "
        "(mimic/learn/start_weights.py); None: uniformly (DeepMimic's RSI)",
    )

    @model_validator(mode="after")
    def _envs_per_worker(self):
        if self.num_workers > self.num_envs:
            raise ValueError(
                f"num_workers ({self.num_workers}) must not exceed num_envs ({self.num_envs})"
            )
        return self


class ExpertConfig(_Strict):
    """Where demonstrations come from for BC and GAIL/GAIfO."""

    source: Literal["checkpoint", "dataset", "linear"] = Field(
        description="checkpoint: roll out a trained policy (run dir or .pt); dataset: an .npz "
        "with obs, actions (and next_obs); linear: a = gain @ obs + bias + noise"
    )
    path: PolicyReference | None = Field(
        None, max_length=4096, description="run dir / checkpoint / .npz for those sources"
    )
    gain: list[Annotated[list[float], Field(max_length=4096)]] | None = Field(None, max_length=4096)
    bias: list[float] | None = Field(None, max_length=4096)
    noise_std: float = Field(0.0, ge=0, le=1e6)
    episodes: int = Field(
        20, ge=1, le=100_000, description="episodes rolled out from a policy expert"
    )

    @model_validator(mode="after")
    def _fields_for_source(self):
        if self.source in ("checkpoint", "dataset") and not self.path:
            raise ValueError(f"expert source {self.source!r} needs 'path'")
        if self.source in ("checkpoint", "dataset"):
            try:
                existing_source(self.path)
            except ValueError as e:
                raise field_error(("path",), str(e), self.path) from None
        if self.source == "linear" and self.gain is None:
            raise ValueError("expert source 'linear' needs 'gain' (action_dim x obs_dim)")
        return self


class PPOConfig(_Strict):
    name: Literal["ppo"] = "ppo"
    gamma: float = Field(0.95, gt=0, lt=1, description="discount γ (DeepMimic imitation 0.95)")
    lam: float = Field(0.95, ge=0, le=1, description="λ of TD(λ) and GAE")
    clip_ratio: float = Field(0.2, gt=0, lt=1, description="PPO ratio clip ε")
    epochs: int = Field(1, ge=1, le=1000)
    minibatch_size: int = Field(256, ge=1, le=MAX_SAMPLES)
    actor_lr: float = Field(2e-5, gt=0, le=1.0, description="Adam (DeepMimic: SGD+momentum 2e-6)")
    critic_lr: float = Field(1e-3, gt=0, le=1.0, description="Adam (DeepMimic: SGD+momentum 5e-4)")
    actor_weight_decay: float = Field(5e-4, ge=0, description="½‖W‖², weights only")
    critic_weight_decay: float = Field(0.0, ge=0)
    normalize_advantages: bool = True
    advantage_clip: float | None = Field(4.0, gt=0, description="after normalising (DeepMimic 4)")
    bound_loss_weight: float = Field(10.0, ge=0, description="keeps the mean in [-1, 1]")
    entropy_coef: float = Field(0.0, ge=0)
    max_grad_norm: float | None = Field(None, gt=0)
    reward_range: tuple[float, float] | None = Field(
        None,
        description="clip TD(λ) targets to [r_min, r_max]/(1-γ); DeepMimic uses (0, 1)",
    )
    kl_target: float | None = Field(
        None,
        gt=0,
        description="adapt the actor step size per iteration towards this mean KL (None: "
        "fixed actor_lr); see mimic/learn/ppo.py",
    )
    normalize_value_targets: bool = Field(
        False, description="the critic learns V·(1-γ), targets in the reward's range"
    )


class TRPOConfig(_Strict):
    name: Literal["trpo", "npg"] = Field(
        "trpo", description="npg: full KL-scaled natural step; trpo: plus backtracking"
    )
    gamma: float = Field(0.99, gt=0, lt=1)
    lam: float = Field(0.97, ge=0, le=1)
    max_kl: float = Field(0.01, gt=0, description="trust region δ on the mean KL")
    cg_iters: int = Field(10, ge=1, le=1000)
    cg_damping: float = Field(0.1, ge=0, description="F + damping·I in the products")
    backtrack_iters: int = Field(10, ge=1, le=1000)
    backtrack_coef: float = Field(0.8, gt=0, lt=1)
    critic_lr: float = Field(1e-3, gt=0, le=1.0, description="Adam")
    critic_epochs: int = Field(5, ge=1, le=1000)
    minibatch_size: int = Field(256, ge=1, le=MAX_SAMPLES)
    critic_weight_decay: float = Field(0.0, ge=0)
    normalize_advantages: bool = True
    reward_range: tuple[float, float] | None = None


class DiscriminatorConfig(_Strict):
    hidden: Hidden = Field([1024, 512])
    lr: float = Field(2e-5, gt=0, le=1.0, description="Adam (AMP: SGD+momentum 1e-5)")
    batch_size: int = Field(
        256, ge=1, le=MAX_SAMPLES, description="expert and agent samples per step"
    )
    steps_per_batch: float = Field(
        2.0, gt=0, le=1000, description="ceil(this × samples/iter / batch_size) steps per iteration"
    )
    weight_decay: float = Field(5e-4, ge=0, description="½ Σ‖W‖² over all weight matrices")
    logit_reg: float = Field(0.05, ge=0, description="½‖W_logit‖² of the output layer")
    init_output_scale: float = Field(1.0, gt=0, le=100)
    obs_norm_samples: int = Field(1_000_000, ge=0, le=10**15)


class AMPConfig(PPOConfig):
    name: Literal["amp"] = "amp"  # type: ignore[assignment]
    disc: DiscriminatorConfig = Field(default_factory=DiscriminatorConfig)
    grad_penalty: float = Field(10.0, ge=0, description="½·mean‖∇D(x_expert)‖² weight")
    expert_buffer: int = Field(100_000, ge=1, le=10_000_000)
    agent_buffer: int = Field(100_000, ge=1, le=10_000_000)
    style_reward_scale: float = Field(2.0, gt=0, description="r = s·max(0, 1 - ¼(d - 1)²)")
    task_reward_lerp: float = Field(
        0.0, ge=0, le=1, description="r = (1-λ)·r_style + λ·r_task (0 for pure imitation)"
    )


class GAILConfig(PPOConfig):
    name: Literal["gail", "gaifo"] = "gail"  # type: ignore[assignment]
    gamma: float = Field(0.99, gt=0, lt=1)
    disc: DiscriminatorConfig = Field(
        default_factory=lambda: DiscriminatorConfig(
            hidden=[256, 256], lr=3e-4, weight_decay=0.0, logit_reg=0.0, steps_per_batch=1.0
        )
    )
    expert: ExpertConfig
    task_reward_lerp: float = Field(0.0, ge=0, le=1)


class BCConfig(_Strict):
    name: Literal["bc"] = "bc"
    expert: ExpertConfig
    epochs_per_iter: int = Field(1, ge=1, le=1000, description="passes over the data per iteration")
    batch_size: int = Field(256, ge=1, le=MAX_SAMPLES)
    lr: float = Field(1e-3, gt=0, le=1.0, description="Adam")
    weight_decay: float = Field(0.0, ge=0)


AlgoConfig = Annotated[
    PPOConfig | TRPOConfig | AMPConfig | GAILConfig | BCConfig, Field(discriminator="name")
]


class WarmStartConfig(_Strict):
    """Start from a trained policy instead of a fresh one: its weights and observation
    normaliser (a shipped policy file, a run directory or a training checkpoint). The value
    function, optimisers and env states start fresh; for the first `critic_iterations` the
    actor stays fixed while the new critic fits the policy's returns, so the first policy
    steps do not follow the advantages of an untrained critic."""

    policy: PolicyReference = Field(
        ..., max_length=4096, description="policy file, run directory or checkpoint"
    )
    critic_iterations: int = Field(10, ge=0, le=1_000_000)

    @field_validator("policy")
    @classmethod
    def _exists(cls, value: str, info: ValidationInfo) -> str:
        if (info.context or {}).get(STORED):
            return value  # the run that started from it is over; the file may be elsewhere now
        return existing_source(value)


class TrainConfig(_Strict):
    """The `train` job: one learner on one env, written to a run directory."""

    env: EnvConfig = Field(default_factory=EnvConfig)
    algo: AlgoConfig = Field(default_factory=PPOConfig)
    policy: PolicyConfig = Field(default_factory=PolicyConfig)
    rollout: RolloutConfig = Field(default_factory=RolloutConfig)
    iterations: int = Field(100, ge=1, le=100_000_000)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    checkpoint_every: int = Field(
        10, ge=1, le=100_000_000, description="iterations between checkpoints"
    )
    keep_checkpoints: int | None = Field(
        None,
        ge=1,
        le=1_000_000,
        description="delete all but the newest N checkpoint files (None: keep all)",
    )
    eval_every: int = Field(
        0, ge=0, le=100_000_000, description="iterations between evaluations (0: at end)"
    )
    eval_episodes: int = Field(8, ge=0, le=10_000)
    max_wall_time_s: float | None = Field(
        None,
        gt=0,
        le=366 * 86400,
        description="stop cleanly (checkpoint + result) after this much wall time",
    )
    max_samples: int | None = Field(
        None,
        ge=1,
        le=10**12,
        description="stop cleanly (checkpoint + result) once this many samples are trained on",
    )
    warm_start: WarmStartConfig | None = Field(
        None, description="start from a trained policy (PPO-based learners)"
    )
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    torch_threads: int = Field(1, ge=1, le=256, description="torch threads of the learner process")

    @model_validator(mode="after")
    def _amp_needs_a_clip(self):
        if self.algo.name == "amp" and self.env.id not in AMP_ENV_IDS:
            raise field_error(
                ("env", "id"),
                f"AMP draws its expert transitions from an AMP env's clip; use one of "
                f"{', '.join(AMP_ENV_IDS)}, not {self.env.id!r}",
                self.env.id,
            )
        return self

    @model_validator(mode="after")
    def _start_weighting_needs_random_starts(self):
        if self.rollout.start_weighting is None:
            return self
        if not isinstance(self.env.kwargs, HumanoidOptions):
            raise field_error(
                ("rollout", "start_weighting"),
                f"start weighting draws the start time of a humanoid env's clip; {self.env.id!r} "
                "has none",
                None,
            )
        reset = self.env.kwargs.reset_options
        if reset.time is not None or reset.frame_index is not None:
            raise field_error(
                ("rollout", "start_weighting"),
                "start weighting draws random start times; env.kwargs.reset_options fixes the "
                "start (time or frame_index)",
                None,
            )
        return self

    @model_validator(mode="after")
    def _warm_start_needs_ppo(self):
        if self.warm_start is not None and self.algo.name not in ("ppo", "amp", "gail", "gaifo"):
            raise field_error(
                ("warm_start",),
                f"a warm start fits the critic under a fixed PPO actor; {self.algo.name!r} "
                "is not PPO-based",
                None,
            )
        return self

    @model_validator(mode="after")
    def _fits_in_memory(self):
        needs = memory_estimate(self)
        total, limit = sum(needs.values()), max_job_memory_bytes()
        if total > limit:
            field, most = max(needs.items(), key=lambda kv: kv[1])
            raise field_error(
                field,
                f"this run needs at least {total / 2**30:.2f} GiB ({most / 2**30:.2f} GiB "
                f"from {'.'.join(field)}), above the limit of {limit / 2**30:.2f} GiB "
                f"({MAX_JOB_MEMORY_VAR}; see mimic/learn/memory.py)",
                None,
            )
        return self


class EvaluateConfig(_Strict):
    """The `evaluate` job: a deterministic policy for K episodes (the metrics of
    docs/deepmimic-reference.md §11)."""

    source: PolicyReference = Field(
        max_length=4096,
        description="a training run directory, a checkpoint file or a shipped policy (policy:NAME)",
    )
    episodes: int = Field(8, ge=1, le=10_000)
    seed: int = Field(12345, ge=0, le=MAX_SEED)
    video: bool = Field(False, description="also write clips/eval.mp4 of the first episode")
    _source_exists = field_validator("source")(existing_source)
    video_seconds: float = Field(10.0, gt=0, le=120)
    name: str = Field(
        "eval", max_length=100, pattern=r"^[A-Za-z0-9_.-]+$", description="record/clip name"
    )
