"""Build the MuJoCo model (MJCF) of a character from its skeleton.

Frames: DeepMimic is y-up; MuJoCo's renderer, plane and default gravity are z-up. The model's
world is z-up and the character's kinematic tree keeps DeepMimic's local frames unchanged
(limbs along local y, knees and elbows about local z). Only the root's free joint converts:
world_mujoco = C · world_clip with C = +90° about x, so clip (x, y, z) -> MuJoCo (x, -z, y).
Local joint rotations are therefore identical in both conventions.

Joints: spherical joints are three hinges (local x, y, z; see euler.py) so that the PD control
runs inside mj_step: per hinge, a position actuator gives the stiffness term
clamp(Kp·(θ* − θ), ±TorqueLim) and the joint's damping Kd gives −Kd·θ̇. MuJoCo's implicitfast
integrator treats joint damping implicitly, which keeps the light feet and hands stable at
1/240 s; damping inside a force-clamped actuator (kv) loses that whenever the clamp is active
and diverges within 0.1 s at 1/240 s (bench/physics.py shows the rates). DeepMimic instead
clamps the sum of both terms of its stable PD; the torque limit here binds the stiffness
term only. Revolute joints are limited hinges. Bodies carry Bullet's explicit inertias
(capsules by their bounding box, as Bullet computes them).
"""

import math
import xml.etree.ElementTree as ET

from mimic.characters.skeleton import Skeleton

# Bullet multiplies the two friction coefficients (0.9 character × 0.9 ground); MuJoCo takes
# the maximum of the pair, so every geom carries the product.
FRICTION = 0.9 * 0.9
# DeepMimic's scene runs physics at 1/1200 s under a stable-PD controller. The PD here, with
# implicit joint damping, is stable at the 1/240 s step of pybullet's port (8 per 30 Hz action).
TIMESTEP = 1.0 / 240.0
HINGE_AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}
# Contact softness of every geom: MuJoCo's solref (time constant s, damping ratio) and the first
# three numbers of solimp (d0, dwidth, width m). The default comes as near DeepMimic's rigid
# contact as MuJoCo allows: the shortest time constant it takes, two physics steps (it raises
# shorter ones to that), critical damping, impedance 0.99. mimic/envs/README.md ("Contact")
# gives the settings measured against MuJoCo's own default (bench/contact.py) and why this.
CONTACT_SOLIMP = (0.99, 0.99, 0.001)
# MuJoCo's default, which every run had before 2026-12-18: what a stored config without
# contact settings (an older checkpoint or policy file) was trained on
SOFT_SOLREF, SOFT_SOLIMP = (0.02, 1.0), (0.9, 0.95, 0.001)


def default_solref(timestep: float) -> tuple[float, float]:
    return (2.0 * timestep, 1.0)


def contact_params(name: str, value, size: int, timestep: float) -> tuple[float, ...]:
    """A solref (size 2) or solimp (size 3) checked; ValueError naming `name` otherwise."""
    try:
        v = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}") from None
    if len(v) != size or not all(math.isfinite(x) and x > 0 for x in v):
        raise ValueError(f"{name} must be {size} positive finite numbers, got {list(v)}")
    if size == 2 and v[0] < 2 * timestep:  # MuJoCo would silently raise it to 2·timestep
        raise ValueError(
            f"{name}: time constant {v[0]:g} s is below 2 × the physics step ({2 * timestep:g} s)"
        )
    if size == 3 and not v[0] <= v[1] < 1.0:
        raise ValueError(f"{name}: impedances must satisfy d0 <= dwidth < 1, got {list(v[:2])}")
    return v


def _fmt(values) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def hinge_names(skeleton: Skeleton) -> list[str]:
    """Actuated hinge names in joint-id order: 3 per spherical joint, 1 per revolute."""
    names = []
    for j in skeleton.joints:
        if j.type == "spherical":
            names += [f"{j.name}_{axis}" for axis in "xyz"]
        elif j.type == "revolute":
            names.append(j.name)
    return names


def build_mjcf(skeleton: Skeleton, timestep: float = TIMESTEP) -> str:
    root = ET.Element("mujoco", model=skeleton.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root, "option", timestep=f"{timestep:.9g}", gravity="0 0 -9.8", integrator="implicitfast"
    )
    ET.SubElement(root, "size", memory="4M")
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", ambient=".4 .4 .4", diffuse=".6 .6 .6")
    ET.SubElement(visual, "global", offwidth="1920", offheight="1080")

    asset = ET.SubElement(root, "asset")
    ET.SubElement(
        asset,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width="512",
        height="512",
        rgb1=".32 .36 .42",
        rgb2=".26 .29 .34",
    )
    ET.SubElement(
        asset,
        "material",
        name="grid",
        texture="grid",
        texrepeat="1 1",
        texuniform="true",
        reflectance=".1",
    )
    ET.SubElement(
        asset,
        "texture",
        name="sky",
        type="skybox",
        builtin="gradient",
        rgb1=".55 .65 .8",
        rgb2=".1 .12 .16",
        width="256",
        height="256",
    )

    default = ET.SubElement(root, "default")
    ET.SubElement(
        default,
        "geom",
        friction=f"{FRICTION:.9g} 0.005 0.0001",
        condim="3",
        solref=_fmt(default_solref(timestep)),
        solimp=_fmt((*CONTACT_SOLIMP, 0.5, 2)),  # MuJoCo's default midpoint and power
    )

    world = ET.SubElement(root, "worldbody")
    ET.SubElement(
        world, "light", name="sun", pos="0 0 6", dir="0 0 -1", directional="true", castshadow="true"
    )
    ET.SubElement(world, "geom", name="ground", type="plane", size="0 0 1", material="grid")

    elements: dict[int, ET.Element] = {}
    for j in skeleton.joints:
        parent = world if j.parent < 0 else elements[j.parent]
        attrs = {"name": j.name, "pos": _fmt(j.offset)}
        if j.type == "none":
            attrs["quat"] = "0.707106781 0.707106781 0 0"  # C: clip y-up -> MuJoCo z-up
        body = ET.SubElement(parent, "body", attrs)
        elements[j.id] = body
        if j.type == "none":
            ET.SubElement(body, "freejoint", name=j.name)
        elif j.type == "spherical":
            for axis in "xyz":
                ET.SubElement(
                    body,
                    "joint",
                    name=f"{j.name}_{axis}",
                    type="hinge",
                    axis=HINGE_AXES[axis],
                    damping=f"{j.kd:.9g}",
                )
        elif j.type == "revolute":
            ET.SubElement(
                body,
                "joint",
                name=j.name,
                type="hinge",
                axis="0 0 1",
                range=_fmt((j.lim_low[0], j.lim_high[0])),
                damping=f"{j.kd:.9g}",
            )
        _add_body_shape(body, skeleton.bodies[j.id])

    actuators = ET.SubElement(root, "actuator")
    for j in skeleton.joints:
        if j.type not in ("spherical", "revolute"):
            continue
        names = [f"{j.name}_{a}" for a in "xyz"] if j.type == "spherical" else [j.name]
        for name in names:
            # Per-hinge torque bound; DeepMimic clamps the norm of a spherical joint's torque.
            ET.SubElement(
                actuators,
                "position",
                name=name,
                joint=name,
                kp=f"{j.kp:.9g}",
                forcerange=_fmt((-j.torque_limit, j.torque_limit)),
            )

    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def _add_body_shape(body: ET.Element, b) -> None:
    rgba = _fmt(b.color)
    attach = b.attach
    if b.shape == "sphere":
        ET.SubElement(
            body,
            "geom",
            name=b.name,
            type="sphere",
            size=f"{b.params[0] / 2:.9g}",
            pos=_fmt(attach),
            rgba=rgba,
        )
    elif b.shape == "capsule":
        r, half = b.params[0] / 2, b.params[1] / 2  # the segment runs along body y
        ends = (attach[0], attach[1] - half, attach[2], attach[0], attach[1] + half, attach[2])
        ET.SubElement(
            body, "geom", name=b.name, type="capsule", size=f"{r:.9g}", fromto=_fmt(ends), rgba=rgba
        )
    elif b.shape == "box":
        ET.SubElement(
            body,
            "geom",
            name=b.name,
            type="box",
            size=_fmt(p / 2 for p in b.params),
            pos=_fmt(attach),
            rgba=rgba,
        )
    else:
        raise ValueError(f"body {b.name}: unknown shape {b.shape!r}")
    ET.SubElement(
        body, "inertial", pos=_fmt(attach), mass=f"{b.mass:.9g}", diaginertia=_fmt(b.inertia())
    )
