"""The PD control of the env's model: a joint driven to a target follows the second-order
response I·θ̈ + kd·θ̇ + kp·(θ − θ*) = 0 that the controller's gains imply.

The env holds PD targets in MuJoCo position actuators (kp, force range = torque limit) with
the joint damping kd (integrated implicitly). The root is fixed 2 m up and gravity is off, so
the joint moves on its own; I is the joint's diagonal entry of the mass matrix. The steps are
small enough that the torque limit does not bind.
"""

import mujoco
import numpy as np
import pytest

from mimic.characters.mjcf import TIMESTEP
from mimic.envs.model import env_mjcf


@pytest.fixture(scope="module")
def fixed_root_model() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(env_mjcf("humanoid3d", TIMESTEP, ()))
    root = spec.body("root")
    root.pos = [0.0, 0.0, 2.0]
    for joint in list(root.joints):
        spec.delete(joint)
    spec.option.gravity = [0.0, 0.0, 0.0]
    return spec.compile()


def second_order_step(inertia: float, kp: float, kd: float, target: float, t: np.ndarray):
    """θ(t) from rest at 0: θ* · (1 − (r2·e^{r1 t} − r1·e^{r2 t})/(r2 − r1)), r = poles."""
    r1, r2 = np.roots([inertia, kd, kp])
    return target * (1.0 - (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)).real


@pytest.mark.parametrize(
    ("joint", "target", "kp", "kd"),
    [
        ("right_elbow", 0.1, 300.0, 30.0),
        ("right_knee", -0.2, 500.0, 50.0),
        ("neck_x", 0.1, 100.0, 10.0),
    ],
)
def test_joint_settles_as_the_gains_imply(fixed_root_model, joint, target, kp, kd):
    m = fixed_root_model
    d = mujoco.MjData(m)
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
    aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, joint)
    dof, qadr = m.jnt_dofadr[jid], m.jnt_qposadr[jid]
    # the controller file's gains made it into the model
    assert m.actuator_gainprm[aid, 0] == kp and m.dof_damping[dof] == kd
    d.ctrl[aid] = target
    mujoco.mj_forward(m, d)
    mass = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mass)
    t = np.arange(1, 121) * m.opt.timestep  # 0.5 s
    theta = []
    for _ in t:
        mujoco.mj_step(m, d)
        theta.append(d.qpos[qadr])
    want = second_order_step(mass[dof, dof], kp, kd, target, t)
    assert np.max(np.abs(np.array(theta) - want)) < 0.05 * abs(target)
    # overdamped, slow pole ≈ kp/kd = 10/s: 63 % of the step after about 0.1 s, no overshoot
    t63 = t[np.argmax(np.array(theta) / target > 0.632)]
    assert 0.08 <= t63 <= 0.12
    assert np.max(np.array(theta) / target) < 1.0
