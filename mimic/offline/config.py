"""Configurations of the offline stages (jobs `dataset`, `dynamics`, `milo`, `bc`).

Torch- and MuJoCo-free, so the API validates submissions with them. A stage names an
earlier stage's output by path (CLI) or by `job:ID` (service; the API resolves it to the
job's stored file); those fields are typed `JobOutput(kind=...)` (mimic/references.py): the
kind of job whose output they take, checked by the API at submit. Defaults follow the thesis
(docs/offline/README.md) where it gives a number; deviations are noted on their fields.
"""

from typing import Annotated, Literal

from pydantic import Field, model_validator

from mimic.errors import field_error
from mimic.learn.config import MAX_SAMPLES, MAX_SEED, Hidden, PolicyConfig, TRPOConfig
from mimic.learn.memory import (
    BYTES_PER_PARAMETER,
    MAX_JOB_MEMORY_VAR,
    max_job_memory_bytes,
    mlp_parameters,
)
from mimic.references import JobOutput
from mimic.strict_config import StrictModel as _Strict

# Upper bounds, as the training config's (mimic/learn/config.py): far above what a study on one
# machine uses, low enough that no single field exhausts it.
MAX_COUNT = 10_000_000  # epochs, iterations, trajectories, steps
MAX_THREADS = 256
# bytes of one stored transition, at most: obs and next obs of the widest humanoid env (229),
# its action (28) and a few per-step flags, float32
OBS, ACT = 229, 28
TRANSITION_BYTES = 4 * (2 * OBS + ACT + 4)


def within_job_memory(needs: dict[tuple[str, ...], int]) -> None:
    """Refuse, at the field that sets the most, a stage whose sizes alone need more than the
    job memory limit: networks at BYTES_PER_PARAMETER per parameter (weights, gradients,
    Adam), a batch at 4 bytes per number through every layer (as mimic/learn/memory.py)."""
    total, limit = sum(needs.values()), max_job_memory_bytes()
    if total > limit:
        field, most = max(needs.items(), key=lambda kv: kv[1])
        raise field_error(
            field,
            f"this stage needs at least {total / 2**20:,.0f} MiB ({most / 2**20:,.0f} MiB from "
            f"{'.'.join(field)}), over the job memory limit of {limit / 2**20:,.0f} MiB "
            f"({MAX_JOB_MEMORY_VAR})",
            None,
        )


def _policy_needs(policy, batch: tuple[str, ...], rows: int) -> dict[tuple[str, ...], int]:
    return {
        ("policy", "hidden"): BYTES_PER_PARAMETER * mlp_parameters([OBS, *policy.hidden, ACT]),
        ("policy", "value_hidden"): BYTES_PER_PARAMETER
        * mlp_parameters([OBS, *policy.value_hidden, 1]),
        batch: 4 * rows * (2 * OBS + ACT + sum(policy.hidden) + sum(policy.value_hidden)),
    }


# Inputs: the output of an earlier job of the kind named (mimic/references.py). A behaviour
# policy's `job:ID` (a train job) stands for its checkpoints inside `iterations`.
BehaviourInput = Annotated[str, JobOutput(kind="train", checkpoints_within="iterations")]
DatasetInput = Annotated[str, JobOutput(kind="dataset")]
DynamicsInput = Annotated[str, JobOutput(kind="dynamics")]


class DatasetConfig(_Strict):
    """Behaviour dataset (docs/offline/README.md §1): per-checkpoint statistics, then (s, a, s')
    transitions from the checkpoints inside the bands, to a target size."""

    behaviour: BehaviourInput | list[BehaviourInput] = Field(
        description="the behaviour policies: a train run directory (all its checkpoints), a "
        "checkpoint or shipped policy file, a list of those, or job:ID of a train job (the API "
        "turns it into that job's checkpoint files)"
    )
    iterations: tuple[int, int] | None = Field(
        None, description="keep checkpoints whose training iteration is in [first, last]"
    )
    cost_band: tuple[float, float] | None = Field(
        None, description="keep checkpoints whose mean DTW cost is in [low, high] (D2, D3 bands)"
    )
    cost_quantiles: tuple[float, float] | None = Field(
        None,
        description="keep checkpoints whose mean DTW cost lies between these quantiles of all "
        "measured checkpoints' costs, e.g. [0.25, 0.75] for a middle band, [0, 0.2] for the best",
    )
    transitions: int = Field(1_000_000, ge=1, le=MAX_COUNT, description="target size (thesis: 1 M)")
    eval_episodes: int = Field(
        8, ge=1, le=10_000, description="K episodes per checkpoint for its statistics"
    )
    horizon: float | None = Field(
        None, gt=0, description="episode horizon in s (thesis: 10 s); None: the env's default"
    )
    stochastic: bool = Field(True, description="behaviour policies sample their actions")
    histogram_bins: int = Field(20, ge=2, le=200)
    seed: int = Field(0, ge=0, le=MAX_SEED)

    @model_validator(mode="after")
    def _bands_ordered(self):
        if self.cost_quantiles is not None and not 0 <= self.cost_quantiles[0] <= 1:
            raise ValueError("cost_quantiles: values must lie in [0, 1]")
        if self.cost_quantiles is not None and not 0 <= self.cost_quantiles[1] <= 1:
            raise ValueError("cost_quantiles: values must lie in [0, 1]")
        for name in ("iterations", "cost_band", "cost_quantiles"):
            band = getattr(self, name)
            if band is not None and band[0] > band[1]:
                raise ValueError(f"{name}: first value {band[0]} exceeds the second {band[1]}")
        if isinstance(self.behaviour, list) and not self.behaviour:
            raise ValueError("behaviour: an empty list of checkpoints")
        needs, limit = TRANSITION_BYTES * self.transitions, max_job_memory_bytes()
        if needs > limit:  # the dataset is held in memory while it is built and saved
            raise field_error(
                ("transitions",),
                f"{self.transitions:,} transitions need at least {needs / 2**20:,.0f} MiB, over "
                f"the job memory limit of {limit / 2**20:,.0f} MiB (MIMICLAB_MAX_JOB_MEMORY_MB)",
                self.transitions,
            )
        return self


class DynamicsConfig(_Strict):
    """Dynamics ensemble (docs/offline/README.md §3: Table 6.2 defaults)."""

    dataset: DatasetInput = Field(description="dataset file (.pt), Minari directory, or job:ID")
    ensemble_size: int = Field(4, ge=2, le=16, description="N models (>= 2 for the bonus)")
    hidden: Hidden = Field([512, 512, 512, 512])
    lr: float = Field(1e-4, gt=0, le=1.0, description="Adam")
    adam_eps: float = Field(1e-4, gt=0)
    batch_size: int = Field(128, ge=1, le=MAX_SAMPLES)
    epochs: int = Field(
        500, ge=1, le=MAX_COUNT, description="passes over the training split (thesis: 500)"
    )
    validation_fraction: float = Field(0.1, gt=0, lt=1, description="held-out episodes")
    replay_trajectories: int = Field(
        16, ge=1, le=100_000, description="trajectories for the replay error"
    )
    replay_steps: int = Field(
        150, ge=1, le=MAX_COUNT, description="at most this many steps replayed"
    )
    checkpoint_every: int = Field(25, ge=1, le=MAX_COUNT, description="epochs between checkpoints")
    seed: int = Field(0, ge=0, le=MAX_SEED)
    torch_threads: int = Field(1, ge=1, le=MAX_THREADS)

    @model_validator(mode="after")
    def _fits_in_memory(self):
        n, params = self.ensemble_size, mlp_parameters([OBS + ACT, *self.hidden, OBS])
        within_job_memory(
            {
                ("hidden",): n * BYTES_PER_PARAMETER * params,
                ("batch_size",): 4 * n * self.batch_size * (2 * OBS + ACT + sum(self.hidden)),
            }
        )
        return self


class ExpertSetConfig(_Strict):
    """Observation-only expert set from the clip (docs/offline/README.md §2)."""

    trajectories: int = Field(
        200, ge=1, le=100_000, description="kinematic playbacks (thesis: 200)"
    )
    horizon: float | None = Field(None, gt=0, description="seconds; None: the dataset's horizon")


class CostDiscriminatorConfig(_Strict):
    """MILO's cost term f (docs/offline/README.md §5); the online learners' classifier is
    mimic.learn.config.DiscriminatorConfig."""

    kind: Literal["rff", "neural"] = Field(
        "rff",
        description="rff: closed-form MMD witness on random Fourier features (eq. 4.4-4.6); "
        "neural: a logistic MLP classifier (the fix §6.5 proposes)",
    )
    features: int = Field(2048, ge=8, le=1 << 16, description="RFF: number of random features")
    bandwidth: float | None = Field(
        None, gt=0, description="RFF: RBF bandwidth σ; None: median pairwise expert distance"
    )
    hidden: Hidden = Field([256, 256], description="neural: hidden sizes")
    lr: float = Field(3e-4, gt=0, le=1.0, description="neural: Adam")
    steps_per_iter: int = Field(
        20, ge=1, le=100_000, description="neural: updates per MILO iteration"
    )
    batch_size: int = Field(512, ge=1, le=MAX_SAMPLES)
    grad_penalty: float = Field(1.0, ge=0, description="neural: ½·mean‖∇D(x_expert)‖² weight")


class MiloConfig(_Strict):
    """MILO from observations (docs/offline/README.md §5)."""

    dataset: DatasetInput = Field(description="behaviour dataset (.pt / Minari dir / job:ID)")
    dynamics: DynamicsInput = Field(description="dynamics ensemble (.pt / job:ID)")
    expert: ExpertSetConfig = Field(default_factory=ExpertSetConfig)
    discriminator: CostDiscriminatorConfig = Field(default_factory=CostDiscriminatorConfig)
    penalty: float = Field(
        0.1, ge=0, le=1, description="λ of c = (1 − λ)·f + λ·b/b̄ (eq. 4.5; b̄: b's data mean)"
    )
    algo: TRPOConfig = Field(default_factory=lambda: TRPOConfig(name="npg", gamma=0.995))
    policy: PolicyConfig = Field(
        default_factory=lambda: PolicyConfig(
            hidden=[256, 256], value_hidden=[256, 256], init_std=0.1, learn_std=True
        )
    )
    samples_per_iter: int = Field(
        4096, ge=1, le=MAX_SAMPLES, description="model samples per iteration"
    )
    num_envs: int = Field(8, ge=1, le=1024)
    iterations: int = Field(100, ge=1, le=MAX_COUNT)
    bc_warmstart_epochs: int = Field(
        0, ge=0, le=MAX_COUNT, description="BC epochs on the offline data first"
    )
    bc_batch_size: int = Field(256, ge=1, le=MAX_SAMPLES)
    bc_lr: float = Field(1e-3, gt=0, le=1.0)
    eval_every: int = Field(
        10, ge=1, le=MAX_COUNT, description="iterations between real-env evaluations"
    )
    eval_episodes: int = Field(4, ge=1, le=10_000)
    checkpoint_every: int = Field(10, ge=1, le=MAX_COUNT)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    torch_threads: int = Field(1, ge=1, le=MAX_THREADS)

    @model_validator(mode="after")
    def _fits_in_memory(self):
        d = self.discriminator
        if d.kind == "rff":  # the random projection and both sets' features
            disc = {("discriminator", "features"): 4 * d.features * (2 * OBS + 2 * d.batch_size)}
        else:
            params = mlp_parameters([2 * OBS, *d.hidden, 1])
            disc = {("discriminator", "hidden"): BYTES_PER_PARAMETER * params}
        within_job_memory(
            {**_policy_needs(self.policy, ("samples_per_iter",), self.samples_per_iter), **disc}
        )
        return self


class BCStageConfig(_Strict):
    """Behaviour cloning on a behaviour dataset (docs/offline/README.md §1)."""

    dataset: DatasetInput = Field(description="behaviour dataset (.pt / Minari dir / job:ID)")
    policy: PolicyConfig = Field(
        default_factory=lambda: PolicyConfig(hidden=[256, 256], value_hidden=[8], learn_std=True)
    )
    epochs: int = Field(50, ge=1, le=MAX_COUNT)
    batch_size: int = Field(256, ge=1, le=MAX_SAMPLES)
    lr: float = Field(1e-3, gt=0, le=1.0, description="Adam")
    eval_every: int = Field(
        10, ge=1, le=MAX_COUNT, description="epochs between real-env evaluations"
    )
    eval_episodes: int = Field(4, ge=1, le=10_000)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    torch_threads: int = Field(1, ge=1, le=MAX_THREADS)

    @model_validator(mode="after")
    def _fits_in_memory(self):
        within_job_memory(_policy_needs(self.policy, ("batch_size",), self.batch_size))
        return self
