"""BVH (Biovision hierarchy) files: a streaming reader with bounded memory, and the writer.

A file is a HIERARCHY of joints (name, OFFSET from the parent, CHANNELS), then MOTION:
`Frames: N`, `Frame Time: T` and N lines of one number per channel, joints in file order.
Rotation channels are Euler angles in degrees applied in the listed order (intrinsic:
"Zrotation Xrotation Yrotation" is R = Rz·Rx·Ry); position channels replace the joint's
offset on their axis. With every channel at zero the skeleton stands in its rest pose.

The reader keeps one line in memory besides the (N, channels) array, and refuses before
allocating anything a file past the caps below; every error names the file, line and field.
"""

import math
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from mimic import quat
from mimic.motion.clip import MAX_DURATION, MotionFormatError

CHANNELS = tuple(f"{axis}{kind}" for kind in ("position", "rotation") for axis in "XYZ")
_AXES = dict(zip("XYZ", np.eye(3), strict=True))

MAX_JOINTS = 1024  # real skeletons have 20-200 (with fingers); 100k is an attack
MAX_FRAMES = 100_000  # with at most MAX_DURATION s in all: a 600 s clip at 166 fps
MAX_VALUES = 20_000_000  # frames x channels: the motion array stays under 160 MB
MIN_FRAME_TIME, MAX_FRAME_TIME = 1e-4, 1.0  # 10 kHz to 1 Hz
MAX_HEADER_LINE = 4096
MAX_NAME = 256


class BvhFormatError(MotionFormatError):
    """A BVH file (or a joint map for one) that cannot be read; names file, line and field."""


@dataclass(frozen=True)
class BvhJoint:
    name: str
    parent: int  # index into Bvh.joints, -1 for the root
    offset: np.ndarray  # (3,) from the parent joint, in its rest frame (file units)
    channels: tuple[str, ...]
    line: int  # where the joint is declared (for error messages)
    end_site: np.ndarray | None = None  # (3,) tip of a leaf joint


@dataclass(frozen=True, eq=False)
class Bvh:
    path: Path
    joints: tuple[BvhJoint, ...]
    frame_time: float
    motion: np.ndarray  # (N, total channels)

    @property
    def num_frames(self) -> int:
        return len(self.motion)

    @cached_property
    def channel_start(self) -> np.ndarray:
        """First column of each joint's channels in `motion`."""
        return np.cumsum([0] + [len(j.channels) for j in self.joints])[:-1]

    @cached_property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    def local_transforms(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Joint j's translation (N, 3) and rotation (N, 4) relative to its parent."""
        joint, start = self.joints[j], self.channel_start[j]
        n = self.num_frames
        t = np.broadcast_to(joint.offset, (n, 3)).copy()
        q = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), (n, 4)).copy()
        for k, name in enumerate(joint.channels):
            values = self.motion[:, start + k]
            if name.endswith("position"):
                t[:, "XYZ".index(name[0])] = values
            else:  # intrinsic order: each rotation acts in the frame the previous ones made
                q = quat.multiply(q, quat.about_axis(_AXES[name[0]], np.radians(values)))
        return t, q


class _Lines:
    """Numbered lines of a text file, blank ones skipped, each at most `limit` characters."""

    def __init__(self, path: Path, f):
        self.path, self.f, self.number = path, f, 0

    def fail(self, msg: str, line: int | None = None) -> BvhFormatError:
        return BvhFormatError(f"{self.path}: line {line or self.number}: {msg}")

    def next(self, what: str, limit: int = MAX_HEADER_LINE) -> list[str]:
        while True:
            try:
                raw = self.f.readline(limit + 1)
            except UnicodeDecodeError:
                raise self.fail("not UTF-8 text", self.number + 1) from None
            self.number += 1
            if not raw:
                raise self.fail(f"the file ends where {what} should be (truncated?)")
            if len(raw) > limit and not raw.endswith("\n"):
                raise self.fail(f"longer than {limit} characters (expected {what})")
            tokens = raw.split()
            if tokens:
                return tokens

    def peek_rest(self) -> str | None:
        """The next non-blank line, or None at the end of the file (for trailing data)."""
        while raw := self.f.readline(MAX_HEADER_LINE):
            self.number += 1
            if raw.strip():
                return raw.strip()[:40]
        return None


def _numbers(lines: _Lines, tokens: list[str], field: str) -> np.ndarray:
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise lines.fail(f"{field}: expected numbers, got {' '.join(tokens)[:80]!r}") from None
    if not np.isfinite(values).all():
        raise lines.fail(f"{field}: non-finite number in {' '.join(tokens)[:80]!r}")
    return values


def _offset(lines: _Lines, owner: str) -> np.ndarray:
    tokens = lines.next(f"the OFFSET of {owner}")
    if tokens[0] != "OFFSET" or len(tokens) != 4:
        raise lines.fail(f"{owner}: expected 'OFFSET x y z', got {' '.join(tokens)[:80]!r}")
    return _numbers(lines, tokens[1:], f"{owner} OFFSET")


def _channels(lines: _Lines, owner: str) -> tuple[str, ...]:
    tokens = lines.next(f"the CHANNELS of {owner}")
    if tokens[0] != "CHANNELS" or len(tokens) < 2 or not tokens[1].isdigit():
        raise lines.fail(f"{owner}: expected 'CHANNELS n name...', got {' '.join(tokens)[:80]!r}")
    count, names = int(tokens[1]), tuple(tokens[2:])
    if count != len(names):
        raise lines.fail(f"{owner} CHANNELS: says {count} channels but lists {len(names)}")
    for name in names:
        if name not in CHANNELS:
            raise lines.fail(
                f"{owner} CHANNELS: unknown channel name {name[:40]!r} "
                f"(known: {', '.join(CHANNELS)})"
            )
    if len(set(names)) != len(names):
        raise lines.fail(f"{owner} CHANNELS: a channel is listed twice in {' '.join(names)}")
    return names


def _open_brace(lines: _Lines, tokens: list[str], owner: str) -> None:
    """A '{' ending the declaration's line, or on the next line."""
    if tokens[-1] != "{":
        tokens = lines.next(f"'{{' opening {owner}")
        if tokens != ["{"]:
            raise lines.fail(f"expected '{{' opening {owner}, got {' '.join(tokens)[:80]!r}")


def _hierarchy(lines: _Lines) -> tuple[BvhJoint, ...]:
    tokens = lines.next("HIERARCHY")
    if tokens != ["HIERARCHY"]:
        raise lines.fail(f"a BVH file starts with 'HIERARCHY', got {' '.join(tokens)[:80]!r}")
    tokens = lines.next("ROOT")
    if tokens[0] != "ROOT":
        raise lines.fail(f"expected 'ROOT name', got {' '.join(tokens)[:80]!r}")
    joints: list[BvhJoint] = []
    stack: list[int] = []  # open joints; -2 marks an open End Site
    names: set[str] = set()
    while True:
        if tokens[0] in ("ROOT", "JOINT"):
            name = " ".join(t for t in tokens[1:] if t != "{")
            if not name or len(name) > MAX_NAME:
                raise lines.fail(f"{tokens[0]}: expected a joint name of 1-{MAX_NAME} characters")
            if name in names:
                raise lines.fail(f"joint name {name!r} is declared twice")
            if len(joints) >= MAX_JOINTS:
                raise lines.fail(f"more than {MAX_JOINTS} joints: not a character skeleton")
            line = lines.number
            _open_brace(lines, tokens, name)
            offset = _offset(lines, name)
            channels = _channels(lines, name)
            joints.append(BvhJoint(name, stack[-1] if stack else -1, offset, channels, line))
            names.add(name)
            stack.append(len(joints) - 1)
        elif tokens[:2] == ["End", "Site"]:
            if not stack or stack[-1] < 0:
                raise lines.fail("'End Site' outside a joint")
            owner = joints[stack[-1]]
            _open_brace(lines, tokens, f"the End Site of {owner.name}")
            site = _offset(lines, f"End Site of {owner.name}")
            joints[stack[-1]] = BvhJoint(**{**owner.__dict__, "end_site": site})
            stack.append(-2)
        elif tokens == ["}"]:
            stack.pop()
            if not stack:
                return tuple(joints)
        else:
            where = joints[stack[-1]].name if stack[-1] >= 0 else "an End Site"
            raise lines.fail(
                f"in {where}: expected JOINT, End Site or '}}', got {' '.join(tokens)[:80]!r}"
            )
        tokens = lines.next("'}' closing the hierarchy")


def _header_value(lines: _Lines, key: list[str], what: str) -> str:
    tokens = lines.next(what)
    if tokens[: len(key)] != key or len(tokens) != len(key) + 1:
        raise lines.fail(f"expected '{' '.join(key)} <value>', got {' '.join(tokens)[:80]!r}")
    return tokens[-1]


def read_bvh(path: str | os.PathLike) -> Bvh:
    """Parse and validate a BVH file. Any problem raises BvhFormatError, and nothing else."""
    path = Path(path)
    try:
        f = path.open(encoding="utf-8", newline=None)
    except OSError as e:
        raise BvhFormatError(f"{path}: cannot read ({e.strerror})") from None
    with f:
        lines = _Lines(path, f)
        joints = _hierarchy(lines)
        if lines.next("MOTION") != ["MOTION"]:
            raise lines.fail("expected 'MOTION' after the hierarchy")
        count = _header_value(lines, ["Frames:"], "'Frames: N'")
        if not count.isdigit():
            raise lines.fail(f"Frames: expected a whole number, got {count[:40]!r}")
        frames = int(count)
        if not 2 <= frames <= MAX_FRAMES:
            raise lines.fail(f"Frames: must be between 2 and {MAX_FRAMES}, got {frames}")
        value = _header_value(lines, ["Frame", "Time:"], "'Frame Time: seconds'")
        try:
            frame_time = float(value)
        except ValueError:
            raise lines.fail(f"Frame Time: expected seconds, got {value[:40]!r}") from None
        _check_sizes(lines, joints, frames, frame_time)
        motion = _frames(lines, joints, frames)
        extra = lines.peek_rest()
        if extra is not None:
            raise lines.fail(f"data after the {frames} frames 'Frames:' announces: {extra!r}")
    return Bvh(path=path, joints=joints, frame_time=frame_time, motion=motion)


def _check_sizes(lines: _Lines, joints: tuple[BvhJoint, ...], frames: int, dt: float) -> None:
    if not math.isfinite(dt) or not MIN_FRAME_TIME <= dt <= MAX_FRAME_TIME:
        raise lines.fail(
            f"Frame Time: must be between {MIN_FRAME_TIME} and {MAX_FRAME_TIME} s, got {dt!r}"
        )
    if (frames - 1) * dt > MAX_DURATION:
        raise lines.fail(
            f"Frames x Frame Time: {(frames - 1) * dt:.6g} s of motion; at most {MAX_DURATION} s"
        )
    width = sum(len(j.channels) for j in joints)
    if frames * width > MAX_VALUES:
        raise lines.fail(f"Frames: {frames} frames x {width} channels exceed {MAX_VALUES} values")
    if width == 0:
        raise lines.fail("the hierarchy has no channels: there is no motion to read")


def _frames(lines: _Lines, joints: tuple[BvhJoint, ...], frames: int) -> np.ndarray:
    fields = [f"{j.name}.{c}" for j in joints for c in j.channels]
    width = len(fields)
    motion = np.empty((frames, width))
    limit = 64 * width + 1024  # generous for any number format
    for f in range(frames):
        tokens = lines.next(f"frame {f} of {frames}", limit)
        if len(tokens) != width:
            raise lines.fail(
                f"frame {f}: expected {width} values (one per channel), got {len(tokens)}"
            )
        try:
            row = np.array(tokens, dtype=float)
        except ValueError:
            row = None
        bad = None if row is None else np.flatnonzero(~np.isfinite(row))
        if row is None or bad.size:
            k = _first_bad(tokens) if row is None else int(bad[0])
            raise lines.fail(f"frame {f}, {fields[k]}: expected a finite number, got {tokens[k]!r}")
        motion[f] = row
    return motion


def _first_bad(tokens: list[str]) -> int:
    for k, t in enumerate(tokens):
        try:
            float(t)
        except ValueError:
            return k
    raise AssertionError("no bad token")


def format_bvh(joints: tuple[BvhJoint, ...], frame_time: float, motion: np.ndarray) -> str:
    """BVH text of a hierarchy given in depth-first order (parents before children)."""
    children: dict[int, list[int]] = {}
    for i, j in enumerate(joints):
        children.setdefault(j.parent, []).append(i)

    def num(v: float) -> str:
        return repr(float(v))

    out = ["HIERARCHY"]

    def write(i: int, depth: int) -> None:
        j, pad = joints[i], "  " * depth
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(f"{pad}{{")
        out.append(f"{pad}  OFFSET {' '.join(num(v) for v in j.offset)}")
        out.append(f"{pad}  CHANNELS {len(j.channels)} {' '.join(j.channels)}".rstrip())
        for c in children.get(i, []):
            write(c, depth + 1)
        if j.end_site is not None:
            site = " ".join(num(v) for v in j.end_site)
            out.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {site}", f"{pad}  }}"])
        out.append(f"{pad}}}")

    write(0, 0)
    out += ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {num(frame_time)}"]
    out += [" ".join(num(v) for v in row) for row in motion]
    return "\n".join(out) + "\n"
