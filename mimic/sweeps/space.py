"""A sweep's search space: per config field (a dotted path into the job's config) a list of
values, a choice, or a range (linear or log, real or integer).

A list and a choice are the same to the samplers (categorical); a range is continuous for
random and TPE sampling and `num` evenly (or log-evenly) spaced points for the grid.
"""

import copy
import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from mimic.errors import field_error

MAX_VALIDATED_CORNERS = 1024  # combinations of extreme values checked together at submit


class Range(BaseModel):
    model_config = ConfigDict(extra="forbid")

    low: float
    high: float
    log: bool = Field(False, description="sample log-uniformly (low > 0)")
    integer: bool = Field(False, description="integers in [low, high]")
    num: int | None = Field(None, ge=1, le=10_000, description="grid points (the grid sampler)")

    @model_validator(mode="after")
    def _ordered(self):
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ValueError("low and high must be finite numbers")
        if self.high < self.low:
            raise ValueError(f"high {self.high} is below low {self.low}")
        if self.log and self.low <= 0:
            raise ValueError(f"a log range needs low > 0; got {self.low}")
        if self.integer and (self.low != int(self.low) or self.high != int(self.high)):
            raise ValueError("an integer range needs whole-number low and high")
        return self

    def cast(self, x: float) -> int | float:
        return int(round(x)) if self.integer else float(x)

    def grid(self) -> list[int | float]:
        n = self.num or 1
        if n == 1 or self.low == self.high:
            return [self.cast(self.low)]
        pts = (
            np.geomspace(self.low, self.high, n)
            if self.log
            else np.linspace(self.low, self.high, n)
        )
        # 12 digits: 0.005, not geomspace's 0.004999999999999999; integers may repeat
        return list(dict.fromkeys(self.cast(float(f"{x:.12g}")) for x in pts))

    def extremes(self) -> list[int | float]:
        return list(dict.fromkeys([self.cast(self.low), self.cast(self.high)]))


class Choice(BaseModel):
    model_config = ConfigDict(extra="forbid")

    choice: list[Any] = Field(min_length=1, max_length=1000)


def parse_dimension(raw: Any) -> Range | Choice:
    """A list -> Choice; a mapping with `choice` -> Choice; otherwise a Range."""
    if isinstance(raw, list):
        return Choice(choice=raw)
    if isinstance(raw, Range | Choice):
        return raw
    if isinstance(raw, dict) and "choice" in raw:
        return Choice.model_validate(raw)
    if isinstance(raw, dict):
        return Range.model_validate(raw)
    raise ValueError(
        "expected a list of values, {choice: [...]} or {low, high[, log, integer, num]}; "
        f"got {type(raw).__name__}"
    )


def values_to_check(dim: Range | Choice, sampler: Literal["grid", "random", "tpe"]) -> list[Any]:
    """Every value this dimension can take, or (a continuous range) its two ends: a schema's
    bounds are intervals, so a range whose ends pass lies inside them."""
    if isinstance(dim, Choice):
        return dim.choice
    return dim.grid() if sampler == "grid" else dim.extremes()


def grid_values(dim: Range | Choice) -> list[Any]:
    return dim.choice if isinstance(dim, Choice) else dim.grid()


def set_path(config: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A copy of `config` with the dotted `path` set to `value` (missing mappings created)."""
    out = copy.deepcopy(config)
    node = out
    keys = path.split(".")
    for i, key in enumerate(keys[:-1]):
        child = node.get(key)
        if child is None:
            child = node[key] = {}
        elif not isinstance(child, dict):
            raise field_error(
                ("space", path),
                f"{'.'.join(keys[: i + 1])} is a {type(child).__name__} in the base config, "
                "not a mapping",
                child,
            )
        node = child
    node[keys[-1]] = value
    return out


def apply(config: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
    for path, value in params.items():
        config = set_path(config, path, value)
    return config
