"""Training checkpoints: one torch file per save, loadable with torch.load(weights_only=True).

The payload is a tagged dict of tensors, numbers and strings: network and normaliser
state_dicts, optimiser states, RNG states, counters, learner buffers and the env slots'
exact states. numpy arrays are stored as tensors and come back as numpy arrays under the
keys they had. A file that is not ours, or is cut short, is refused with CheckpointError.
"""

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mimic.atomic import save_atomic

FORMAT = "mimiclab-train-checkpoint"
VERSION = 1
_NUMPY_TAG = "__numpy__"


class CheckpointError(ValueError):
    pass


def _pack(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return {_NUMPY_TAG: torch.from_numpy(np.ascontiguousarray(obj))}
    if isinstance(obj, dict):
        return {k: _pack(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_pack(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _unpack(obj: Any) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {_NUMPY_TAG}:
            return obj[_NUMPY_TAG].numpy()
        return {k: _unpack(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unpack(v) for v in obj]
    return obj


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write atomically: a reader (or a resume after a kill) never sees half a file."""
    doc = {"format": FORMAT, "version": VERSION, **_pack(payload)}
    save_atomic(path, lambda tmp: torch.save(doc, tmp))


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        doc = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # corrupt zip, foreign pickle with disallowed globals, ...
        raise CheckpointError(
            f"{path}: not a loadable MimicLab checkpoint ({type(e).__name__}: "
            f"{str(e).splitlines()[0] if str(e) else 'no detail'})"
        ) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a MimicLab training checkpoint (no {FORMAT!r} tag)")
    if doc.get("version") != VERSION:
        raise CheckpointError(
            f"{path}: checkpoint format version {doc.get('version')}, this build reads {VERSION}"
        )
    return _unpack({k: v for k, v in doc.items() if k not in ("format", "version")})
