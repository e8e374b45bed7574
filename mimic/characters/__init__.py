"""Characters: the DeepMimic humanoid as a MuJoCo model, and the clip-pose <-> qpos mapping.

`skeleton` and `kinematics` are numpy-only; `load_character` (MuJoCo) is imported on first use
so that the service's API process can read skeletons and clips without loading MuJoCo.
"""

from mimic.characters.kinematics import forward_kinematics
from mimic.characters.skeleton import Skeleton, load_skeleton

__all__ = ["Character", "Skeleton", "forward_kinematics", "load_character", "load_skeleton"]


def __getattr__(name: str):
    if name in ("Character", "load_character"):
        from mimic.characters import character

        return getattr(character, name)
    raise AttributeError(f"module 'mimic.characters' has no attribute {name!r}")
