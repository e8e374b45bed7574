"""Atomic file writes: write a temp file beside the target, then rename it over the target.

A reader (the API, a resumed run, a worker on another host) sees the old file or the new one,
never half of one: os.replace is atomic within a file system, and the temp file sits in the
target's folder so it is on the same one.
"""

import os
from collections.abc import Callable
from pathlib import Path


def save_atomic(path: str | os.PathLike, write: Callable[[Path], object]) -> None:
    """`write(tmp)` writes the content to the temp path; it then replaces `path`."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(path: str | os.PathLike, data: bytes | str) -> None:
    raw = data.encode() if isinstance(data, str) else data
    save_atomic(path, lambda tmp: tmp.write_bytes(raw))
