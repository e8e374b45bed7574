"""Reference-typed config fields: the fields whose value names an artifact a run opens.

A config field is marked with one of the markers below in `typing.Annotated`, e.g.

    motion: Annotated[str, MotionRef()] = Field("walk", max_length=4096)
    dataset: Annotated[str, JobOutput(kind="dataset")] = Field(...)

The marker changes nothing about how pydantic validates the field (constraints, validators
and JSON schema are the field's own); it says what the value is, so a service can turn its
stored-artifact references (`upload:NAME`, `checkpoint:ID`, `job:ID`, `policy:NAME`; see
backend/references.py) into files and judge plain paths there, and only there.
`reference_fields(model, config)` finds the marked fields of a config dict.

Torch-, MuJoCo- and Gymnasium-free (the API imports it).
"""

import types
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo

Location = tuple[str | int, ...]


@dataclass(frozen=True)
class Reference:
    """Base of the markers: a string field that names an artifact (a file or a stored one)."""


@dataclass(frozen=True)
class MotionRef(Reference):
    """A motion clip: a shipped clip's name (walk, spinkick, ...), `upload:NAME`, or a clip
    file's path."""


@dataclass(frozen=True)
class PolicyRef(Reference):
    """A trained policy: a policy file, a training run directory or checkpoint file,
    `policy:NAME` (a shipped policy), `checkpoint:ID`, or `job:ID` (that job's newest
    checkpoint)."""


@dataclass(frozen=True)
class JobOutput(Reference):
    """The output of an earlier job of kind `kind`, as a file or directory path or as `job:ID`
    (or `checkpoint:ID`) of such a job.

    `job:ID` stands for the job's output, its newest checkpoint, once the job succeeded. With
    `checkpoints_within` naming a sibling field that holds a [first, last] band of steps, a
    `job:ID` in the field itself (not an item of a list) stands instead for every checkpoint of
    the job whose step lies in that band (all of them where the band is unset), the job
    finished or not."""

    kind: str
    checkpoints_within: str | None = None


MotionReference = Annotated[str, MotionRef()]
PolicyReference = Annotated[str, PolicyRef()]


def reference_fields(
    model: type[BaseModel], config: Any, loc: Location = ()
) -> Iterator[tuple[Location, Any, Reference]]:
    """(location, value, marker) of every string of `config` that sits in a marked field of
    `model`: nested models, lists (each item located by its index), optional fields and unions
    included. A discriminated union (`Field(discriminator=...)`) is walked as the member its
    tag names; a union without one as each member the value could be (a field marked in any
    of them counts, once). Fields the config leaves out (their defaults) and values of another
    shape than the field's (the model reports those) yield nothing. In config order."""
    if not isinstance(config, Mapping):
        return
    fields = model.model_fields
    for key, value in config.items():
        info = fields.get(key) if isinstance(key, str) else None
        if info is None:
            continue
        yield from _walk(
            info.annotation, value, (*loc, key), _marker(info.metadata), info.discriminator
        )


def _marker(metadata: Any) -> Reference | None:
    return next((m for m in metadata if isinstance(m, Reference)), None)


def _walk(
    tp: Any, value: Any, loc: Location, marker: Reference | None, discriminator: Any = None
) -> Iterator[tuple[Location, Any, Reference]]:
    while get_origin(tp) is Annotated:
        tp, *metadata = get_args(tp)
        marker = marker or _marker(metadata)
        for m in metadata:
            if isinstance(m, FieldInfo) and m.discriminator is not None:
                discriminator = m.discriminator
    if value is None:
        return
    if marker is not None and isinstance(value, str):
        yield loc, value, marker
        return
    origin = get_origin(tp)
    if origin is Union or origin is types.UnionType:
        members = [m for m in get_args(tp) if m is not type(None)]
        if isinstance(discriminator, str):
            member = _tagged(members, discriminator, value)
            if member is not None:
                yield from _walk(member, value, loc, marker)
            return
        seen: set[Location] = set()
        for member in members:
            for found in _walk(member, value, loc, marker):
                if found[0] not in seen:
                    seen.add(found[0])
                    yield found
        return
    if origin in (list, tuple, set, frozenset) and isinstance(value, list):
        args = get_args(tp)
        for i, item in enumerate(value):
            if origin is tuple and args and args[-1] is not Ellipsis:
                if i >= len(args):
                    return
                item_tp = args[i]
            else:
                item_tp = args[0] if args else Any
            yield from _walk(item_tp, item, (*loc, i), marker)
        return
    if origin is dict and isinstance(value, Mapping):
        args = get_args(tp)
        for k, item in value.items():
            yield from _walk(args[1] if args else Any, item, (*loc, k), marker)
        return
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        yield from reference_fields(tp, value, loc)


def _tagged(members: list[Any], discriminator: str, value: Any) -> Any:
    """The member of a discriminated union whose tag the value carries (None: no such)."""
    if not isinstance(value, Mapping) or discriminator not in value:
        return None
    for member in members:
        bare = member
        while get_origin(bare) is Annotated:
            bare = get_args(bare)[0]
        if not (isinstance(bare, type) and issubclass(bare, BaseModel)):
            continue
        field = bare.model_fields.get(discriminator)
        if field is not None and get_origin(field.annotation) is Literal:
            if value[discriminator] in get_args(field.annotation):
                return bare
    return None
