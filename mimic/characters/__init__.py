"""Characters: the DeepMimic humanoid as a MuJoCo model, and the clip-pose <-> qpos mapping."""

from mimic.characters.character import Character, load_character
from mimic.characters.skeleton import Skeleton, load_skeleton

__all__ = ["Character", "Skeleton", "load_character", "load_skeleton"]
