"""The env's MuJoCo model: the character's MJCF (mimic.characters.mjcf) plus what the env
reads every step.

- framelinvel/frameangvel sensors at every body centre (joint order): body velocities in one
  read after mj_sensorVel;
- a contact sensor per fall body against the ground ("found" = number of contacts), filled
  by every mj_step from the contacts of the state that step started from;
MuJoCo reports a contact once two geoms touch (distance <= 0). DeepMimic also counts pairs up
to 1 mm apart; a geom margin would make MuJoCo report those too, but in MuJoCo 4.0 such
contacts also act in the solver (the geom gap no longer exempts them), lifting everything 1 mm,
so the env keeps the physics and counts touching pairs only.
"""

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco

from mimic.characters.character import Character
from mimic.characters.mjcf import build_mjcf
from mimic.characters.skeleton import load_skeleton

GROUND = "ground"


@dataclass(frozen=True)
class EnvModel:
    character: Character
    velocity_sensors: int  # sensordata address of 2 × J × 3 body-centre velocities
    fall_sensors: slice  # sensordata of the fall bodies' ground-contact counts
    ground_geom: int


def env_mjcf(character: str, timestep: float, fall_bodies: tuple[int, ...]) -> str:
    skeleton = load_skeleton(character)
    root = ET.fromstring(build_mjcf(skeleton, timestep))
    sensors = ET.SubElement(root, "sensor")
    for kind in ("framelinvel", "frameangvel"):
        for j in skeleton.joints:  # objtype "body" = at the body's centre of mass
            ET.SubElement(sensors, kind, name=f"{kind}_{j.name}", objtype="body", objname=j.name)
    for b in fall_bodies:
        name = skeleton.joints[b].name
        ET.SubElement(
            sensors, "contact", name=f"fall_{name}", geom1=GROUND, body2=name, num="1", data="found"
        )
    return ET.tostring(root, encoding="unicode")


def build_env_model(character: str, timestep: float, fall_bodies: tuple[int, ...]) -> EnvModel:
    skeleton = load_skeleton(character)
    model = mujoco.MjModel.from_xml_string(env_mjcf(character, timestep, fall_bodies))
    first = mujoco.mj_name2id(
        model, mujoco.mjtObj.mjOBJ_SENSOR, f"framelinvel_{skeleton.joints[0].name}"
    )
    n_vel = 6 * skeleton.num_joints
    adr = int(model.sensor_adr[first])
    return EnvModel(
        character=Character(skeleton=skeleton, model=model),
        velocity_sensors=adr,
        fall_sensors=slice(adr + n_vel, adr + n_vel + len(fall_bodies)),
        ground_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, GROUND),
    )
