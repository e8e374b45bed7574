"""Errors the engine reports to whoever submitted the work."""

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError


class ConfigError(ValueError):
    """The configuration cannot run, for a reason the run itself found (a clip that does not
    load, a fall body the character lacks, expert data of the wrong width). `field` is the
    dotted config path to blame, e.g. "env.kwargs" or "algo.expert.path"."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field, self.message = field, message


def field_error(loc: tuple[str | int, ...], message: str, value: object) -> ValidationError:
    """A pydantic ValidationError located at `loc`, for validators that see more than one
    field (a model validator's own errors are located at the model)."""
    error = PydanticCustomError("value_error", "{reason}", {"reason": message})
    return ValidationError.from_exception_data(
        "config", [InitErrorDetails(type=error, loc=loc, input=value)]
    )


def prefixed(error: ValidationError, *prefix: str | int) -> ValidationError:
    """The same errors, located under `prefix`."""
    details = [
        InitErrorDetails(
            type=e["type"], loc=(*prefix, *e["loc"]), input=e["input"], ctx=e.get("ctx", {})
        )
        for e in error.errors()
    ]
    return ValidationError.from_exception_data("config", details)
