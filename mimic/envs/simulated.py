"""`SimulatedCharacter`: the simulated character's numbers of the current step, computed in
place by the compiled kernels of step_kernel.py from MuJoCo's arrays.

MjData must have current kinematics, COM positions and velocity sensors (mj_kinematics,
mj_comPos, mj_comVel, mj_sensorVel, or mj_forward). The model carries framelinvel/frameangvel
sensors of every body centre at `velocity_sensors` (model.py).
"""

import mujoco
import numpy as np

from mimic.characters.character import Character
from mimic.envs import step_kernel as kernel
from mimic.envs.amp_features import POSE_BLOCK, AmpLayout
from mimic.envs.character_state import CharacterState, heading, parent_indices


class SimulatedCharacter:
    def __init__(self, character: Character, velocity_sensors: int, local_root_amp: bool = False):
        m = character.model
        sk = character.skeleton
        n = sk.num_joints
        self.body_ids = np.asarray(character.body_ids, dtype=np.int64)
        self.parents = parent_indices(sk).astype(np.int64)
        self.velocity_sensors = int(velocity_sensors)
        free = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, sk.joints[0].name)
        self.root_dof = int(m.jnt_dofadr[free])
        rev = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
            for j in sk.joints
            if j.type == "revolute"
        ]
        self.revolute_qpos = m.jnt_qposadr[rev].astype(np.int64)
        self.revolute_dof = m.jnt_dofadr[rev].astype(np.int64)
        mass = m.body_mass[self.body_ids]
        self.mass_fraction = mass / mass.sum()
        self.joint_weights = sk.joint_weights()
        self.joint_end_effectors = np.array(sk.end_effectors, dtype=np.int64)

        layout = AmpLayout(sk)
        self.local_root_amp = bool(local_root_amp)
        self._amp = (
            layout.spherical.astype(np.int64),
            layout.pose_sph_normal.astype(np.int64),
            layout.pose_sph_tangent.astype(np.int64),
            layout.pose_rev.astype(np.int64),
            layout.end_effectors.astype(np.int64),
            layout.vel_sph.astype(np.int64),
            layout.vel_rev.astype(np.int64),
        )
        # x slots of the vectors that depend on the heading frame: end effectors, and with a
        # heading-frame root its normal, tangent and velocities
        turned = list(layout.pose_ee[::3])
        if self.local_root_amp:
            turned = [1, 4] + turned + [POSE_BLOCK, POSE_BLOCK + 3]
        self.turned = np.array(turned, dtype=np.int64)

        self.joint_pos = np.zeros((n, 3))
        self.body_pos = np.zeros((n, 3))
        self.body_rot = np.zeros((n, 3, 3))
        self.body_vel = np.zeros((n, 3))
        self.body_angvel = np.zeros((n, 3))
        self.local_rot = np.zeros((n - 1, 3, 3))
        self.local_angvel = np.zeros((n - 1, 3))
        self.root_vel = np.zeros(3)
        self.revolute_angle = np.zeros(len(rev))
        self.revolute_rate = np.zeros(len(rev))
        self.misc = np.zeros(kernel.MISC_SIZE)

    # -- per step ------------------------------------------------------------------------------

    def read(self, d: mujoco.MjData) -> None:
        self.root_vel = kernel.read_state(
            d.xpos, d.xipos, d.xmat, d.sensordata, d.subtree_com, d.qvel,
            self.body_ids, self.parents, self.velocity_sensors, self.root_dof,
            self.mass_fraction, self.joint_pos, self.body_pos, self.body_rot, self.body_vel,
            self.body_angvel, self.local_rot, self.local_angvel, self.misc,
        )  # fmt: skip
        self.revolute_angle = d.qpos[self.revolute_qpos]
        self.revolute_rate = d.qvel[self.revolute_dof]

    @property
    def heading(self) -> float:
        return float(self.misc[kernel.MISC_HEADING])

    @property
    def peak_velocity(self) -> float:
        return float(self.misc[kernel.MISC_PEAK_VELOCITY])

    @property
    def com_pos(self) -> np.ndarray:
        return self.misc[kernel.MISC_COM : kernel.MISC_COM + 3].copy()

    @property
    def root_pos(self) -> np.ndarray:
        return self.misc[kernel.MISC_ROOT : kernel.MISC_ROOT + 3].copy()

    def observation(self, out: np.ndarray, start: int, world_root: bool) -> None:
        kernel.observation(
            self.joint_pos, self.body_pos, self.body_rot, self.body_vel, self.body_angvel,
            self.heading, world_root, out, start,
        )  # fmt: skip

    def amp_block(self, out: np.ndarray, state: CharacterState | None = None) -> None:
        """The 113 numbers (pose 71 + velocity 42) of this step's state, or of `state` (e.g.
        a reference state), in that state's heading frame."""
        x = self if state is None else state
        h = self.heading if state is None else float(heading(state.root_rot))
        kernel.amp_state_block(
            x.joint_pos, x.body_pos, x.body_rot, x.body_angvel, x.local_rot, x.local_angvel,
            np.ascontiguousarray(x.root_vel), x.revolute_angle, x.revolute_rate, h,
            self.local_root_amp, *self._amp, out,
        )  # fmt: skip

    def imitation_errors(self, ref_row: np.ndarray, offset: np.ndarray, out: np.ndarray) -> None:
        kernel.imitation_errors(
            self.joint_pos, self.body_rot, self.body_vel, self.body_angvel, self.local_rot,
            self.local_angvel, self.root_vel, self.heading, self.mass_fraction,
            self.joint_weights, self.joint_end_effectors, ref_row, offset, out,
        )  # fmt: skip

    def state(self) -> CharacterState:
        """A CharacterState copy of this step's numbers."""
        return CharacterState(
            joint_pos=self.joint_pos.copy(),
            body_pos=self.body_pos.copy(),
            body_rot=self.body_rot.copy(),
            body_vel=self.body_vel.copy(),
            body_angvel=self.body_angvel.copy(),
            root_vel=self.root_vel.copy(),
            revolute_angle=self.revolute_angle.copy(),
            revolute_rate=self.revolute_rate.copy(),
            com_pos=self.com_pos,
            com_vel=self.mass_fraction @ self.body_vel,
            local_rot=self.local_rot.copy(),
            local_angvel=self.local_angvel.copy(),
        )
