"""The `env` section of a training config, typed per env id (torch-, MuJoCo- and Gymnasium-free).

Each of MimicLab's envs has a model of its options (the keyword arguments of gym.make) whose
defaults are the env's own, so the API validates a submission field by field and publishes
the schema. Other ids come from an allow-list: Gymnasium's built-in continuous-control tasks
(MuJoCo and classic control; the learners need a Box action space) plus the ids an operator
adds with MIMICLAB_EXTRA_ENV_IDS (comma-separated, matched exactly). An id is never imported
as "module:Env" unless the operator listed exactly that string.
"""

import math
import os
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from mimic.characters.mjcf import (
    CONTACT_SOLIMP,
    SOFT_SOLIMP,
    SOFT_SOLREF,
    TIMESTEP,
    contact_params,
)
from mimic.env_ids import AMP_ID, HEADING_AMP_ID, IMITATE_ID, SIM_ENV_ID
from mimic.errors import field_error, prefixed
from mimic.motion.library import validated_motion_name
from mimic.references import MotionReference
from mimic.strict_config import StrictModel as _Strict

_MUJOCO_TASKS = [
    "Ant", "HalfCheetah", "Hopper", "Humanoid", "HumanoidStandup", "InvertedDoublePendulum",
    "InvertedPendulum", "Pusher", "Reacher", "Swimmer", "Walker2d",
]  # fmt: skip
GYMNASIUM_IDS = frozenset(
    [f"{task}-v{v}" for task in _MUJOCO_TASKS for v in (4, 5)]
    + ["Pendulum-v1", "MountainCarContinuous-v0"]
)
EXTRA_ENV_IDS_VAR = "MIMICLAB_EXTRA_ENV_IDS"


def extra_env_ids() -> frozenset[str]:
    return frozenset(
        s.strip() for s in os.environ.get(EXTRA_ENV_IDS_VAR, "").split(",") if s.strip()
    )


# validation context of a config read back from a checkpoint or policy file
STORED = "stored"


class ResetOptionsModel(_Strict):
    """mimic/envs/reset_options.py: the start time and the perturbation of the initial state."""

    time: float | None = Field(None, ge=0, le=3600, description="reference start time (s)")
    frame_index: int | None = Field(None, ge=0, le=1_000_000, description="start at this frame")
    random_rotation: bool = False
    rotation_range_deg: float = Field(40.0, ge=0, le=180)
    knee_rotation: bool = False
    state_noise: float = Field(0.0, ge=0, le=10, description="ε of U(−ε, ε) pose/velocity noise")
    velocity_scale: float = Field(1.0, ge=0, le=10, description="α: initial velocity scale")
    random_heading: bool = False

    @model_validator(mode="after")
    def _one_start(self):
        if self.time is not None and self.frame_index is not None:
            raise ValueError("reset options 'time' and 'frame_index' exclude each other")
        return self


class RewardWeights(_Strict):
    """DeepMimic's five imitation terms' weights (mimic/envs/reward.py), normalised by the sum."""

    pose: float = Field(0.5, ge=0, le=1000)
    velocity: float = Field(0.05, ge=0, le=1000)
    end_effector: float = Field(0.15, ge=0, le=1000)
    root: float = Field(0.2, ge=0, le=1000)
    com: float = Field(0.1, ge=0, le=1000)

    @model_validator(mode="after")
    def _not_all_zero(self):
        if sum(self.model_dump().values()) <= 0:
            raise ValueError("reward weights must not all be zero")
        return self


class EnvOptions(_Strict):
    """Keyword arguments of gym.make for one env id."""

    def gym_kwargs(self) -> dict[str, Any]:
        return self.model_dump()

    def for_evaluation(self) -> "EnvOptions":
        """The options evaluation uses: the same, except training-only settings at defaults."""
        return self


class HumanoidOptions(EnvOptions):
    """Options every humanoid env takes (mimic/envs/base.py, mimic/envs/README.md)."""

    motion: MotionReference = Field(
        "walk",
        max_length=4096,
        description="shipped clip (walk, spinkick, ...), upload:NAME, or a clip file path",
    )
    horizon: float = Field(20.0, gt=0, le=3600, description="episode length (s)")
    control_hz: float = Field(30.0, gt=0, le=1 / TIMESTEP, description="policy steps per second")
    timestep: float = Field(TIMESTEP, ge=1e-4, le=0.05, description="physics step (s)")
    reset_options: ResetOptionsModel = Field(default_factory=ResetOptionsModel)
    fall_bodies: list[Annotated[str, Field(max_length=64)] | int] | None = Field(
        None, max_length=64, description="bodies whose ground contact is a fall (None: the clip's)"
    )
    kinematic: bool = Field(False, description="replay the reference instead of simulating")
    episode_metrics: bool = Field(True, description="DTW cost and pose error at episode end")
    pose_termination: float | None = Field(
        None, gt=0, le=100, description="end the episode once a step's pose error exceeds this"
    )
    contact_solref: tuple[float, float] | None = Field(
        None,
        description="MuJoCo solref of every contact: time constant (s, at least 2 × timestep) "
        "and damping ratio; None: (2 × timestep, 1), the stiffest MuJoCo takes",
    )
    contact_solimp: tuple[float, float, float] = Field(
        CONTACT_SOLIMP, description="MuJoCo solimp of every contact: d0, dwidth (< 1), width (m)"
    )

    # settings a recipe may change to shape training (shorter episodes, early termination);
    # evaluation runs with the env's defaults for them, so a policy passes by imitating
    TRAINING_ONLY: ClassVar[tuple[str, ...]] = ("horizon", "pose_termination")

    def for_evaluation(self) -> "HumanoidOptions":
        fields = type(self).model_fields
        return self.model_copy(update={k: fields[k].default for k in self.TRAINING_ONLY})

    @field_validator("motion")
    @classmethod
    def _motion_exists(cls, value: str) -> str:
        return validated_motion_name(value)

    @model_validator(mode="before")
    @classmethod
    def _stored_contact(cls, data: Any, info: ValidationInfo) -> Any:
        """A stored config from before the contact settings ran on MuJoCo's default contact:
        it keeps it (a resumed run, an older policy evaluated on what it was trained on)."""
        if isinstance(data, dict) and (info.context or {}).get(STORED):
            return {"contact_solref": SOFT_SOLREF, "contact_solimp": SOFT_SOLIMP, **data}
        return data

    @field_validator("contact_solref", "contact_solimp")
    @classmethod
    def _contact(cls, value: tuple[float, ...] | None, info: ValidationInfo):
        if value is None:
            return None
        timestep = info.data.get("timestep", TIMESTEP)
        return contact_params(info.field_name, value, len(value), timestep)

    @model_validator(mode="after")
    def _whole_substeps(self):
        substeps = round(1.0 / (self.control_hz * self.timestep))
        if substeps < 1 or abs(substeps * self.timestep - 1.0 / self.control_hz) > 1e-9:
            raise ValueError(
                f"control_hz: the control period 1/{self.control_hz:g} s must be a whole number "
                f"of physics steps of {self.timestep:g} s"
            )
        if self.pose_termination is not None and not self.episode_metrics:
            raise ValueError("pose_termination needs episode_metrics=True")
        return self


class ImitateOptions(HumanoidOptions):
    reward_weights: RewardWeights = Field(default_factory=RewardWeights)


class AMPOptions(HumanoidOptions):
    pass


class HeadingAMPOptions(HumanoidOptions):
    motion: MotionReference = Field(
        "run", max_length=4096, description=HumanoidOptions.model_fields["motion"].description
    )
    episode_metrics: bool = Field(False, description="DeepMimic has no DTW test in task scenes")
    reset_options: ResetOptionsModel = Field(
        default_factory=lambda: ResetOptionsModel(random_heading=True)
    )


class GymOptions(EnvOptions):
    """Scalar keyword arguments of a Gymnasium task (no strings: a task's file options, like
    MuJoCo's xml_file, would name files of the server)."""

    model_config = ConfigDict(extra="allow")
    __pydantic_extra__: dict[str, bool | int | float]

    max_episode_steps: int | None = Field(None, ge=1, le=1_000_000)

    @model_validator(mode="after")
    def _finite(self):
        for key, value in (self.__pydantic_extra__ or {}).items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{key}: must be finite")
        if len(self.__pydantic_extra__ or {}) > 32:
            raise ValueError("at most 32 options")
        return self


OPTIONS: dict[str, type[EnvOptions]] = {
    IMITATE_ID: ImitateOptions,
    AMP_ID: AMPOptions,
    HEADING_AMP_ID: HeadingAMPOptions,
}


# made by the engine itself (MILO's learned model, mimic/offline), never named by a config
ENGINE_ENV_IDS = frozenset([SIM_ENV_ID])


def allowed(env_id: str) -> bool:
    """May a config name this env id?"""
    return env_id in OPTIONS or env_id in GYMNASIUM_IDS or env_id in extra_env_ids()


class EnvConfig(_Strict):
    id: str = Field(
        "InvertedPendulum-v5",
        max_length=200,
        description=f"one of MimicLab's envs ({', '.join(OPTIONS)}), a Gymnasium continuous-"
        f"control task (MuJoCo, classic control) or an id the operator allowed "
        f"({EXTRA_ENV_IDS_VAR})",
    )
    kwargs: ImitateOptions | AMPOptions | HeadingAMPOptions | GymOptions = Field(
        default_factory=GymOptions,
        description="keyword arguments of gym.make, typed by the env id: "
        + ", ".join(f"{k}: {v.__name__}" for k, v in OPTIONS.items())
        + ", any other id: GymOptions",
    )
    action_scaling: Literal["box", "none"] = Field(
        "box",
        description="box: the policy's [-1, 1] maps linearly onto the env's action box; "
        "none: the policy acts in the env's own units (MimicLab envs are already normalised "
        "like DeepMimic's network outputs)",
    )

    @model_validator(mode="before")
    @classmethod
    def _typed_options(cls, data: Any, info: ValidationInfo) -> Any:
        """kwargs validated by the model of the env id, errors located under env.kwargs."""
        if not isinstance(data, dict):
            return data
        env_id = data.get("id", cls.model_fields["id"].default)
        if not isinstance(env_id, str) or not allowed(env_id):
            known = sorted([*OPTIONS, *GYMNASIUM_IDS])
            raise field_error(
                ("id",),
                f"env id {env_id!r} is not allowed; known ids: {', '.join(known)} "
                f"(an operator can allow more with {EXTRA_ENV_IDS_VAR})",
                env_id,
            )
        options = OPTIONS.get(env_id, GymOptions)
        kwargs = data.get("kwargs", {})
        if type(kwargs) is options:
            return data
        if isinstance(kwargs, EnvOptions):
            kwargs = kwargs.model_dump(exclude_unset=True)
        try:
            typed = options.model_validate(kwargs, context=info.context)
        except ValidationError as e:
            raise prefixed(e, "kwargs") from None
        return {**data, "kwargs": typed}
