"""The sweep file: a base job + a search space + seeds + an objective + a budget + a sampler
and a pruner (docs/sweeps.md). `check_points` validates every point of the space against the
job kind's own config model, so a range that leaves the schema is refused at `space.<field>`.
"""

import itertools
import math
import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from mimic.errors import field_error, prefixed
from mimic.sweeps.space import (
    MAX_VALIDATED_CORNERS,
    Choice,
    Range,
    apply,
    grid_values,
    parse_dimension,
    values_to_check,
)

MAX_TRIALS = 100_000
PATH_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$"


class BaseJob(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: str = Field(max_length=64, description="a job kind (mimic.jobs.kinds)")
    config: dict[str, Any] = Field(default_factory=dict, description="what every trial shares")


class Objective(BaseModel):
    model_config = ConfigDict(extra="forbid")

    metric: str = Field(min_length=1, max_length=200, description="a metric the job logs")
    mode: Literal["last", "best"] = Field("last", description="the series' last or best value")
    direction: Literal["min", "max"] = "min"


class Budget(BaseModel):
    model_config = ConfigDict(extra="forbid")

    trials: int | None = Field(
        None, ge=1, le=MAX_TRIALS, description="jobs in all (seeds count); grid default: all"
    )
    concurrency: int = Field(4, ge=1, le=1000, description="trials queued or running at once")


class Sampler(BaseModel):
    model_config = ConfigDict(extra="forbid")

    type: Literal["grid", "random", "tpe"] = "random"
    seed: int = Field(0, ge=0, le=2**32 - 1)
    startup_trials: int = Field(10, ge=1, le=10_000, description="TPE: random trials first")


class Pruner(BaseModel):
    model_config = ConfigDict(extra="forbid")

    type: Literal["none", "median", "successive_halving"] = "none"
    metric: str | None = Field(
        None, max_length=200, description="the intermediate value (default: objective.metric)"
    )
    startup_trials: int = Field(5, ge=0, description="median: finished trials before pruning")
    warmup_steps: int = Field(0, ge=0, description="median: steps a trial runs unpruned")
    min_resource: int = Field(1, ge=1, description="successive halving: steps of the 1st rung")
    reduction_factor: int = Field(3, ge=2, le=100, description="successive halving: 1/η kept")


class SweepSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str | None = Field(None, max_length=200)
    base: BaseJob
    space: dict[str, Range | Choice] = Field(min_length=1, max_length=64)
    seeds: list[int] = Field(
        default_factory=lambda: [0], min_length=1, max_length=1000, description="per point"
    )
    seed_field: str = Field("seed", pattern=PATH_PATTERN, description="dotted config path")
    objective: Objective
    budget: Budget = Field(default_factory=Budget)
    sampler: Sampler = Field(default_factory=Sampler)
    pruner: Pruner = Field(default_factory=Pruner)

    @field_validator("space", mode="before")
    @classmethod
    def _dimensions(cls, raw: Any) -> Any:
        if not isinstance(raw, dict):
            return raw
        out = {}
        for path, dim in raw.items():
            if not isinstance(path, str) or not _is_path(path):
                raise field_error((str(path),), "not a dotted config path", path)
            try:
                out[path] = parse_dimension(dim)
            except (ValueError, ValidationError) as e:
                raise field_error((path,), _reason(e), dim) from None  # under `space`
        return out

    @field_validator("seeds", mode="before")
    @classmethod
    def _seed_count(cls, raw: Any) -> Any:
        return list(range(raw)) if isinstance(raw, int) and not isinstance(raw, bool) else raw

    @model_validator(mode="after")
    def _consistent(self):
        if len(set(self.seeds)) != len(self.seeds):
            raise field_error(("seeds",), "seeds repeat", self.seeds)
        if self.seed_field in self.space:
            raise field_error(("space", self.seed_field), "is the seed field; use `seeds`", None)
        if self.sampler.type == "grid":
            for path, dim in self.space.items():
                if isinstance(dim, Range) and dim.num is None:
                    raise field_error(("space", path), "the grid sampler needs `num` points", None)
            if self.budget.trials is None:
                self.budget.trials = min(self.grid_size() * len(self.seeds), MAX_TRIALS)
        elif self.budget.trials is None:
            raise field_error(
                ("budget", "trials"), f"required for a {self.sampler.type} sweep", None
            )
        return self

    @property
    def intermediate_metric(self) -> str:
        return self.pruner.metric or self.objective.metric

    def grid_size(self) -> int:
        return math.prod(len(grid_values(d)) for d in self.space.values())

    @property
    def trials(self) -> int:
        """Trials the sweep will create: its budget, or fewer if the grid is smaller."""
        assert self.budget.trials is not None
        if self.sampler.type == "grid":
            return min(self.budget.trials, self.grid_size() * len(self.seeds))
        return self.budget.trials

    def trial_config(self, base_config: dict[str, Any], params: dict[str, Any], seed: int):
        return apply(base_config, {**params, self.seed_field: seed})


def _is_path(path: str) -> bool:
    return re.match(PATH_PATTERN, path) is not None


def _reason(e: Exception) -> str:
    if isinstance(e, ValidationError):
        return "; ".join(
            f"{'.'.join(map(str, err['loc'])) or 'value'}: {err['msg']}" for err in e.errors()
        )
    return str(e)


def _blame(
    spec: SweepSpec, e: ValidationError, params: list[str], varied: list[str]
) -> tuple[str, ...]:
    """The space field (or `seeds`) an error of the kind's model falls on: the one at the
    error's location, else the first field varied."""
    for err in e.errors():
        loc = ".".join(str(p) for p in err["loc"])
        for path in params:
            if loc == path or loc.startswith(path + "."):
                return ("seeds",) if path == spec.seed_field else ("space", path)
    path = varied[0]
    return ("seeds",) if path == spec.seed_field else ("space", path)


def check_points(spec: SweepSpec, config_model: type[BaseModel], base_config: dict[str, Any]):
    """Validate the base, then every value of each field (the ends of a continuous range)
    alone, then combinations of the extremes together (fields checked jointly by the model,
    like rows × dim); raises a ValidationError located at `base.config...`, `space.<field>`
    or `seeds`."""
    try:
        config_model.model_validate(base_config)
    except ValidationError as e:
        raise prefixed(e, "base", "config") from None
    candidates = {p: values_to_check(d, spec.sampler.type) for p, d in spec.space.items()}
    candidates[spec.seed_field] = spec.seeds
    first = {p: v[0] for p, v in candidates.items()}
    for path, values in candidates.items():
        for value in values:
            _check(spec, config_model, base_config, {**first, path: value}, [path])
    ends = {p: list(dict.fromkeys([v[0], v[-1]])) for p, v in candidates.items()}
    for combo in itertools.islice(itertools.product(*ends.values()), MAX_VALIDATED_CORNERS):
        _check(spec, config_model, base_config, dict(zip(ends, combo, strict=True)), list(ends))


def _check(spec, config_model, base_config, params, varied) -> None:
    try:
        config_model.model_validate(apply(base_config, params))
    except ValidationError as e:
        shown = dict(params)
        loc = _blame(spec, e, list(params), varied)
        raise field_error(
            loc, f"the point {shown} leaves the schema: {_reason(e)}", shown
        ) from None
