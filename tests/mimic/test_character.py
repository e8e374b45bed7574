"""mimic.characters: the MuJoCo humanoid built from the character file, and the mappings."""

import json

import mujoco
import numpy as np
import pytest

from mimic.characters import forward_kinematics, load_character, load_skeleton
from mimic.characters.character import C_MAT
from mimic.characters.mjcf import build_mjcf
from mimic.characters.skeleton import DATA_DIR
from mimic.motion import load_motion, motion_path, shipped_motions

ALL_CLIPS = sorted(shipped_motions())
BULLET_INERTIA = {  # as Bullet computes them from the shapes (README, "The humanoid in MuJoCo")
    "root": (0.01944,) * 3,
    "chest": (0.06776,) * 3,
    "neck": (0.00840,) * 3,
    "right_hip": (0.06757, 0.00907, 0.06757),
    "right_knee": (0.04453, 0.00500, 0.04453),
    "right_ankle": (0.00093, 0.00329, 0.00286),
    "right_shoulder": (0.01013, 0.00202, 0.01013),
    "right_elbow": (0.00439, 0.00107, 0.00439),
    "right_wrist": (0.00032,) * 3,
}


@pytest.fixture(scope="module")
def character():
    return load_character("humanoid3d")


def body(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def test_model_structure(character):
    m = character.model
    assert m.nbody == 16  # world + 15 bodies
    assert (m.nq, m.nv, m.nu) == (35, 34, 28)  # free 7/6 + 8 x 3 hinges + 4 hinges
    assert m.body_mass[1:].sum() == pytest.approx(45.0)
    assert m.opt.timestep == pytest.approx(1 / 240)
    assert tuple(m.opt.gravity) == pytest.approx((0.0, 0.0, -9.8))  # DeepMimic's g


@pytest.mark.parametrize("name", sorted(BULLET_INERTIA))
def test_inertias_match_bullet(character, name):
    got = character.model.body_inertia[body(character.model, name)]
    assert got == pytest.approx(BULLET_INERTIA[name], abs=6e-6)


def test_shapes_and_sizes(character):
    m = character.model
    geom = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g): g for g in range(m.ngeom)}
    assert m.geom_type[geom["root"]] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert m.geom_size[geom["root"], 0] == pytest.approx(0.09)
    thigh = geom["right_hip"]
    assert m.geom_type[thigh] == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert m.geom_size[thigh, :2] == pytest.approx([0.055, 0.15])  # radius, half segment
    # capsule axis along the body's y: its local z axis is the body y axis
    axis = np.zeros(9)
    mujoco.mju_quat2Mat(axis, m.geom_quat[thigh])
    assert abs(axis.reshape(3, 3)[:, 2] @ [0, 1, 0]) == pytest.approx(1.0)
    assert m.geom_pos[thigh] == pytest.approx([0, -0.21, 0])
    foot = geom["right_ankle"]
    assert m.geom_type[foot] == mujoco.mjtGeom.mjGEOM_BOX
    assert m.geom_size[foot] == pytest.approx([0.0885, 0.0275, 0.045])
    assert m.geom_pos[foot] == pytest.approx([0.045, -0.0225, 0])
    assert m.geom_friction[:, 0] == pytest.approx(np.full(m.ngeom, 0.81))


def test_joint_limits_gains_and_torque_bounds(character):
    m = character.model
    sk = character.skeleton

    def joint(name):
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

    assert m.jnt_range[joint("right_knee")] == pytest.approx([-3.14, 0.0])
    assert m.jnt_range[joint("left_elbow")] == pytest.approx([0.0, 3.14])
    assert not m.jnt_limited[joint("chest_x")]  # spherical limits are not simulated
    for a in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        j = sk.joint(name.rsplit("_", 1)[0] if name[-2:] in ("_x", "_y", "_z") else name)
        assert m.actuator_gainprm[a, 0] == pytest.approx(j.kp)  # position actuator: kp
        assert m.actuator_biasprm[a, 2] == 0.0  # damping sits on the joint, not in the clamp
        assert m.dof_damping[m.jnt_dofadr[m.actuator_trnid[a, 0]]] == pytest.approx(j.kd)
        assert m.actuator_forcerange[a] == pytest.approx([-j.torque_limit, j.torque_limit])
    assert sk.joint("chest").kp == 1000 and sk.joint("neck").kd == 10
    assert sk.joint("right_ankle").torque_limit == 90


def test_skeleton_weights_and_end_effectors():
    sk = load_skeleton()
    w = sk.joint_weights()
    assert w[0] == pytest.approx(1 / 4.8) and w[8] == 0.0
    assert sk.end_effectors == (5, 8, 11, 14)
    assert sk.pose_size == 43 and sk.frame_size == 44


def test_unknown_character():
    with pytest.raises(KeyError, match="unknown character"):
        load_skeleton("dog9d")


def test_no_collision_between_parent_and_child(character):
    """Shin and foot overlap in the zero pose; only non-adjacent pairs may touch."""
    m = character.model
    pose = np.zeros(43)
    pose[1] = 3.0  # in the air, all joints at zero
    for s in (3, 7, 11, 15, 20, 24, 29, 34, 38):
        pose[s] = 1.0

    def contact_pairs(model):
        d = mujoco.MjData(model)
        d.qpos[:] = character.pose_to_qpos(pose)
        mujoco.mj_forward(model, d)
        return {
            (model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]) for c in d.contact[: d.ncon]
        }

    shin, foot = body(m, "right_knee"), body(m, "right_ankle")
    assert not any(m.body_parentid[a] == b or m.body_parentid[b] == a for a, b in contact_pairs(m))
    # the shapes do overlap: without MuJoCo's parent filter they collide
    unfiltered = mujoco.MjModel.from_xml_string(build_mjcf(character.skeleton))
    unfiltered.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
    assert (shin, foot) in contact_pairs(unfiltered)


def test_root_touches_the_ground_when_lying(character):
    m = character.model
    d = mujoco.MjData(m)
    d.qpos[:3] = [0, 0, 0.085]  # pelvis sphere (r 0.09) just into the ground
    d.qpos[3:7] = [1, 0, 0, 0]  # clip y now along MuJoCo's horizontal: lying on its back
    mujoco.mj_forward(m, d)
    pairs = {(m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]) for c in d.contact[: d.ncon]}
    assert (0, body(m, "root")) in pairs or (body(m, "root"), 0) in pairs


# -- mappings ------------------------------------------------------------------------------


def canonical(pose):
    """Flip quaternions to w >= 0 (q and -q are the same rotation)."""
    pose = pose.copy()
    for s in (3, 7, 11, 15, 20, 24, 29, 34, 38):
        pose[..., s : s + 4] *= np.where(pose[..., s : s + 1] < 0, -1.0, 1.0)
    return pose


def clip_samples(name, n=60):
    m = load_motion(motion_path(name))
    t = np.linspace(0.0, 2 * m.duration, n) + 1e-4
    return m, t, m.sample_pose(t), m.sample_velocity(t)


@pytest.mark.parametrize("name", ALL_CLIPS)
def test_pose_qpos_round_trip(character, name):
    _, _, pose, vel = clip_samples(name)
    qpos = character.pose_to_qpos(pose)
    assert np.allclose(character.qpos_to_pose(qpos), canonical(pose), atol=1e-9)
    qvel = character.velocity_to_qvel(pose, vel)
    assert np.allclose(character.qvel_to_velocity(qpos, qvel), vel, atol=1e-7)


@pytest.mark.parametrize("name", ALL_CLIPS)
def test_hinge_decomposition_stays_away_from_its_singularity(character, name):
    _, _, pose, _ = clip_samples(name, 400)
    qpos = character.pose_to_qpos(pose)
    middle = [
        character.model.jnt_qposadr[j]
        for j in range(character.model.njnt)
        if mujoco.mj_id2name(character.model, mujoco.mjtObj.mjOBJ_JOINT, j).endswith("_y")
    ]
    assert np.degrees(np.abs(qpos[:, middle]).max()) < 80.0


@pytest.mark.parametrize("name", ["walk", "spinkick", "cartwheel", "getup_facedown"])
def test_qvel_is_the_rate_of_change_of_qpos(character, name):
    """Within a frame interval the clip moves at its frame velocity; the mapped qvel must be
    the derivative of the mapped qpos, and the root's world angular velocity must survive."""
    m = load_motion(motion_path(name))
    model, data = character.model, mujoco.MjData(character.model)
    h = 1e-6
    for i in range(0, m.num_frames - 1, 9):
        t = m.frame_times[i]
        pose, vel = m.sample_pose(t), m.sample_velocity(t)
        q0, q1 = character.pose_to_qpos(pose), character.pose_to_qpos(m.sample_pose(t + h))
        fd = np.zeros(model.nv)
        mujoco.mj_differentiatePos(model, fd, h, q0, q1)
        qvel = character.velocity_to_qvel(pose, vel)
        assert qvel == pytest.approx(fd, abs=2e-3 * max(1.0, np.abs(fd).max()))
        data.qpos[:], data.qvel[:] = q0, qvel
        mujoco.mj_forward(model, data)
        world = np.zeros(6)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, 1, world, 0)
        assert world[:3] == pytest.approx(C_MAT @ vel[3:6], abs=1e-9)  # angular, world frame


def direct_fk(pose):
    """Joint origins by walking the character file's tree with rotation matrices."""
    joints = json.loads((DATA_DIR / "humanoid3d.txt").read_text())["Skeleton"]["Joints"]

    def mat(q):
        w, x, y, z = q / np.linalg.norm(q)
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )

    size = {"none": 7, "spherical": 4, "revolute": 1, "fixed": 0}
    pos, rot, k = {}, {}, 0
    for j in sorted(joints, key=lambda j: j["ID"]):
        i, kind = j["ID"], j["Type"]
        if kind == "none":
            pos[i], rot[i] = pose[0:3], mat(pose[3:7])
        else:
            p = j["Parent"]
            offset = np.array([j["AttachX"], j["AttachY"], j["AttachZ"]])
            if kind == "spherical":
                local = mat(pose[k : k + 4])
            elif kind == "revolute":
                c, s = np.cos(pose[k]), np.sin(pose[k])
                local = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            else:
                local = np.eye(3)
            pos[i] = pos[p] + rot[p] @ offset
            rot[i] = rot[p] @ local
        k += size[kind]
    return np.array([pos[i] for i in range(len(joints))])


@pytest.mark.parametrize("name", ALL_CLIPS)
def test_joint_positions_equal_direct_forward_kinematics(character, name):
    _, _, poses, _ = clip_samples(name, 25)
    mujoco_fk = character.joint_positions(poses)
    assert mujoco_fk.shape == (25, 15, 3)
    numpy_fk, _ = forward_kinematics(character.skeleton, poses)
    for k, pose in enumerate(poses):
        expected = direct_fk(pose)
        assert np.abs(mujoco_fk[k] - expected).max() < 1e-6
        assert np.abs(numpy_fk[k] - expected).max() < 1e-6


def test_zero_pose_joint_positions(character):
    """Zero-pose joint positions relative to the root: the Attach offsets of humanoid3d.txt
    summed down the tree (neck: chest 0.236151 + neck 0.223894)."""
    pose = np.zeros(43)
    for s in (3, 7, 11, 15, 20, 24, 29, 34, 38):
        pose[s] = 1.0
    p = character.joint_positions(pose)
    assert p[2] == pytest.approx([0, 0.460045, 0], abs=1e-4)  # neck
    assert p[5] == pytest.approx([0, -0.831416, 0.084887], abs=1e-4)  # right ankle
    assert p[8] == pytest.approx([-0.02405, -0.054, 0.18311], abs=2e-4)  # right wrist


def test_frame_conversion_puts_clip_up_on_mujoco_z(character):
    """Clip y-up -> MuJoCo z-up: a standing pose has its head above its root along +z."""
    m = load_motion(motion_path("walk"))
    data = mujoco.MjData(character.model)
    data.qpos[:] = character.pose_to_qpos(m.sample_pose(0.0))
    mujoco.mj_kinematics(character.model, data)
    root, head = data.xpos[1], data.xpos[body(character.model, "neck")]
    assert root[2] == pytest.approx(m.poses[0, 1])  # clip height -> MuJoCo z
    assert head[2] - root[2] > 0.4


@pytest.mark.parametrize("contacts", [True, False])
def test_pd_control_is_stable_at_the_default_time_step(character, contacts):
    """Random targets for 3 s at 1/240 s: the light feet and hands must not diverge (they did
    while the damping sat inside the force-clamped actuators)."""
    m, rng = character.model, np.random.default_rng(0)
    d = mujoco.MjData(m)
    pose = load_motion(motion_path("walk")).sample_pose(0.0)
    d.qpos[:] = character.pose_to_qpos(pose)
    d.qpos[2] += 0.01
    if not contacts:
        m = mujoco.MjModel.from_xml_string(build_mjcf(character.skeleton))
        m.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_GRAVITY
        )
    for _ in range(12):  # a new random target every 0.25 s
        d.ctrl[:] = d.qpos[7:] + rng.uniform(-1.0, 1.0, m.nu)
        mujoco.mj_step(m, d, nstep=60)
        assert np.isfinite(d.qacc).all()
        assert np.abs(d.qvel).max() < 100.0
