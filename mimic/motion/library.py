"""The clips shipped in the repository's motions/ folder, found by short name."""

import os
from pathlib import Path

MOTIONS_DIR = Path(os.environ.get("MIMICLAB_MOTIONS", Path(__file__).parents[2] / "motions"))


def shipped_motions() -> dict[str, Path]:
    """Short name ("walk") -> clip file, for every humanoid3d_*.txt in motions/."""
    return {
        p.stem.removeprefix("humanoid3d_"): p for p in sorted(MOTIONS_DIR.glob("humanoid3d_*.txt"))
    }


def motion_path(name_or_path: str | os.PathLike) -> Path:
    """A shipped clip's short name ("walk", "humanoid3d_walk") or a path to a clip file."""
    path = Path(name_or_path)
    try:
        if path.is_file():
            return path
    except OSError:  # e.g. a name longer than the file system takes: not a file
        pass
    shipped = shipped_motions()
    name = str(name_or_path).removeprefix("humanoid3d_").removesuffix(".txt")
    if name in shipped:
        return shipped[name]
    raise FileNotFoundError(
        f"no motion {str(name_or_path)!r}: not a file, and not a shipped clip "
        f"({', '.join(shipped)})"
    )


def validated_motion_name(value: str) -> str:
    """`value` if it names a clip motion_path can find; otherwise the ValueError a pydantic
    field validator reports as a validation error of that field."""
    try:
        motion_path(value)
    except FileNotFoundError as e:
        raise ValueError(str(e)) from None
    except OSError as e:  # a name the file system cannot look up (ENAMETOOLONG)
        raise ValueError(f"no motion file {value[:80]!r}...: {e.strerror}") from None
    return value
