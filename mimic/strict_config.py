"""The base of the engine's configuration models: unknown fields are refused, so a misspelt key
is an error that names it instead of a default silently used."""

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
