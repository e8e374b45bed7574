"""`HumanoidEnv`: the MuJoCo humanoid following a reference clip, shared by the imitate, AMP
and heading envs (which add their reward, observation extras and rules).

Physics: the env's model (model.py: the character's MJCF with PD position actuators, joint
damping, velocity and contact sensors; implicitfast). One action is held for
`substeps = 1/(control_hz·timestep)` calls of mj_step (default 8 × 1/240 s at 30 Hz); after
each, the fall bodies' contact sensors (of the state that step started from) are read. The
per-step numbers of the character come from the compiled kernels of step_kernel.py.

Reference: the clip at t0 + k/control_hz (reference.py), turned by the episode's origin
heading and moved by a root offset: at every cycle wrap of a cyclic clip its x, z are
re-synced to the simulated root (docs/deepmimic-reference.md §5). The lift that resolves
ground penetration at reset moves the character only.
"""

import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from mimic.characters.mjcf import CONTACT_SOLIMP, TIMESTEP, contact_params, default_solref
from mimic.envs import step_kernel, termination
from mimic.envs.action import ActionMap
from mimic.envs.amp_features import POSE_BLOCK, TRANSITION_SIZE, VEL_BLOCK
from mimic.envs.character_state import CharacterState
from mimic.envs.character_state import heading as heading_of
from mimic.envs.model import build_env_model
from mimic.envs.observation import observation_bounds
from mimic.envs.reference import ReferenceTrack
from mimic.envs.rendering import HumanViewer
from mimic.envs.reset_options import ResetOptions, perturb, start_bin, start_time
from mimic.envs.simulated import SimulatedCharacter
from mimic.envs.state_map import StateMap
from mimic.eval import buffer_size
from mimic.eval.pose_error import MISSING_STEP_COST
from mimic.motion import Motion, load_motion, motion_path
from mimic.render import RenderSettings, SceneRenderer

MotionArg = str | os.PathLike


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def dtw_frontier(state: Mapping[str, Any]) -> np.ndarray:
    """The (2, k+2) DTW frontier (row, column) of a get_state() dict; states saved before
    the frontier (checkpoints of older runs) hold the whole table D[:k+2, :k+2] as "dtw"."""
    if "dtw_frontier" in state:
        return np.asarray(state["dtw_frontier"], dtype=float)
    table = np.asarray(state["dtw"], dtype=float)
    return np.stack([table[-1, :], table[:, -1]])


class HumanoidEnv(gym.Env, EzPickle):
    # "human" (MuJoCo's viewer window) is offered only where there is a display to open it on.
    metadata = {
        "render_modes": ["rgb_array"] + (["human"] if _has_display() else []),
        "render_fps": 30,
    }

    phase_input = False  # observation starts with the clip phase
    world_root = True  # root body rotation/velocities in the world frame (RecordWorldRootRot)
    local_root_amp = False  # AMP root features in the heading frame (task scenes)
    end_at_clip_end = False  # terminate when an acyclic clip's reference time reaches its end
    default_reset: Mapping[str, Any] = {}

    def __init__(
        self,
        motion: MotionArg = "walk",
        horizon: float = 20.0,
        control_hz: float = 30.0,
        timestep: float = TIMESTEP,
        reset_options: Mapping[str, Any] | None = None,
        fall_bodies: Iterable[str | int] | None = None,
        kinematic: bool = False,
        episode_metrics: bool = True,
        render_mode: str | None = None,
        render_width: int = 480,
        render_height: int = 480,
        render_ghost: bool = False,
        pose_termination: float | None = None,
        contact_solref: Iterable[float] | None = None,
        contact_solimp: Iterable[float] = CONTACT_SOLIMP,
    ):
        EzPickle.__init__(
            self,
            motion=motion,
            horizon=horizon,
            control_hz=control_hz,
            timestep=timestep,
            reset_options=reset_options,
            fall_bodies=fall_bodies,
            kinematic=kinematic,
            episode_metrics=episode_metrics,
            render_mode=render_mode,
            render_width=render_width,
            render_height=render_height,
            render_ghost=render_ghost,
            pose_termination=pose_termination,
            contact_solref=contact_solref,
            contact_solimp=contact_solimp,
        )
        self.motion: Motion = load_motion(motion_path(motion))
        self.horizon = _positive("horizon", horizon)
        self.control_hz = _positive("control_hz", control_hz)
        self.timestep = _positive("timestep", timestep)
        self.control_dt = 1.0 / self.control_hz
        self.substeps = round(self.control_dt / self.timestep)
        if self.substeps < 1 or abs(self.substeps * self.timestep - self.control_dt) > 1e-9:
            raise ValueError(
                f"the control period 1/{self.control_hz:g} s must be a whole number of physics "
                f"steps of {self.timestep:g} s"
            )
        self.horizon_steps = max(1, round(self.horizon * self.control_hz))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            why = " (human needs a display: DISPLAY is not set)" if render_mode == "human" else ""
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}{why}"
            )
        self.render_mode = render_mode
        self.kinematic = bool(kinematic)
        self.episode_metrics = bool(episode_metrics)
        # a training-time early termination (MimicKit's pose termination): the episode ends
        # once a step's pose error (the frame cost of mimic.eval.pose_error) exceeds this
        if pose_termination is not None:
            _positive("pose_termination", pose_termination)
            if not self.episode_metrics:
                raise ValueError("pose_termination needs episode_metrics=True")
        self.pose_termination = pose_termination
        self._default_reset = ResetOptions.from_mapping(
            {**self.default_reset, **(reset_options or {})}
        )

        skeleton = self.motion.skeleton
        names = fall_bodies
        if names is None:
            names = termination.default_fall_bodies(skeleton, self.motion.name)
        self.fall_bodies = termination.resolve_fall_bodies(skeleton, names)
        built = build_env_model(skeleton.name, self.timestep, self.fall_bodies)
        self.character = built.character
        sk = self.character.skeleton
        self.model = self.character.model
        m = self.model
        # every geom the same: MuJoCo mixes a contact's two geoms' values (docs: solmix)
        solref = default_solref(self.timestep) if contact_solref is None else contact_solref
        m.geom_solref[:] = contact_params("contact_solref", solref, 2, self.timestep)
        m.geom_solimp[:, :3] = contact_params("contact_solimp", contact_solimp, 3, self.timestep)
        self.data = mujoco.MjData(m)
        self._ground = built.ground_geom
        self._clearance = termination.GroundClearance(
            m, np.array([g for g in range(m.ngeom) if g != self._ground])
        )
        # Fall-contact counts, a view that stays valid for the life of self.data.
        self._fall_contacts = self.data.sensordata[built.fall_sensors]
        self._fall_ones = np.ones(len(self.fall_bodies))
        self._actuator_qpos = m.jnt_qposadr[m.actuator_trnid[:, 0]]

        self._sim = SimulatedCharacter(self.character, built.velocity_sensors, self.local_root_amp)
        self._smap = StateMap(self.character)
        self._actions = ActionMap(sk)
        self.action_space = self._actions.space
        # DeepMimic's normalised action = box action × these (mimic/envs/action.py)
        self.deepmimic_action_units = self._actions.spec_units.copy()
        low, high = observation_bounds(self.phase_input)
        goal_low, goal_high = self.goal_bounds
        self.observation_space = spaces.Box(
            low=np.r_[low, goal_low].astype(np.float32),
            high=np.r_[high, goal_high].astype(np.float32),
            dtype=np.float32,
        )
        self._dtw_size = buffer_size(self.horizon, self.control_hz)
        # the episode's running DTW (step_kernel.dtw_append): the frontier row and column of
        # its table D, and both pose-sample series
        self._dtw = np.full((2, self.horizon_steps + 2), np.inf)
        self._dtw_samples = np.zeros((2, self.horizon_steps + 1, sk.num_joints, 3))
        # per step: AMP blocks of this and the previous state, imitation error terms
        block = POSE_BLOCK + VEL_BLOCK
        self._amp_cur, self._amp_prev = np.zeros(block), np.zeros(block)
        self._errors = np.zeros(len(step_kernel.ERRORS))

        self._settings = RenderSettings(width=render_width, height=render_height)
        self.render_ghost = bool(render_ghost)
        self._renderer: SceneRenderer | None = None
        self._viewer: HumanViewer | None = None
        self._ref: ReferenceTrack | None = None

    # -- hooks for the concrete envs ---------------------------------------------------------

    goal_size = 0
    goal_bounds: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())

    def _reset_task(self) -> None:
        """Draw the episode's goal (after the character is placed)."""

    def _goal(self) -> np.ndarray:
        return np.zeros(0)

    def _task_step(self, com_before: np.ndarray, fallen: bool) -> dict:
        """Advance the goal; returns reward terms of the task."""
        return {}

    def _reward(self, fallen: bool, task: dict) -> tuple[float, dict]:
        raise NotImplementedError

    # -- episode -----------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        super().reset(seed=seed)
        opts = self._default_reset.merged(options)
        rng = self.np_random
        t0 = start_time(opts, self.motion.frame_times, rng)
        heading = float(rng.uniform(-np.pi, np.pi)) if opts.random_heading else 0.0
        self._ref = ReferenceTrack(self.motion, self.control_dt, t0, heading)
        ref_pose, ref_vel = self._ref.pose_velocity(0)
        pose, vel = perturb(opts, self.character.skeleton, ref_pose, ref_vel, rng)

        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self._smap.qpos(pose)
        d.qvel[:] = self._smap.qvel(d.qpos, pose, vel)
        d.ctrl[:] = d.qpos[self._actuator_qpos]  # hold the start pose until the first action
        mujoco.mj_kinematics(m, d)
        low = self._clearance.lowest(d)
        if low < 0.0 and not self.kinematic:  # a kinematic replay is the clip, as it is
            d.qpos[2] += termination.LIFT_CLEARANCE - low  # MuJoCo z is up
        mujoco.mj_forward(m, d)
        self._sim.read(d)
        # The lift is the character's alone: the reference keeps the clip's heights, as
        # DeepMimic measures end-effector heights from the kinematic origin and drops the
        # lift from the root at the first cycle wrap (SyncKinCharNewCycle).
        self._offset = np.zeros(3)

        self._k = 0
        self._cycle = self._ref.cycle(0)
        # AMP: the state before the start is the reference one control step earlier
        self._sim.amp_block(self._amp_prev, self._ref.state(-1).translated(self._offset))
        self._amp_prev_heading = heading_of(self._ref.state(-1).root_rot)
        self._record_joints()
        self._reset_task()
        amp_obs = self._amp_obs()
        return self._observation(), self._base_info(True, False, amp_obs)

    def set_start_weights(self, weights: Iterable[float] | None) -> None:
        """Draw later resets' start times by these weights of equal bins of the clip (None:
        uniformly); while set, an episode's last info holds the bins it started and ended in
        (`start_bin`, `end_bin`) and whether it `failed` (fell, or strayed past
        pose_termination)."""
        self._default_reset = self._default_reset.merged({"start_weights": weights})

    @property
    def start_bins(self) -> int:
        return self._default_reset.start_bins

    def step(self, action):
        if self._ref is None:
            raise RuntimeError("call reset() before step()")
        action = np.asarray(action, dtype=float)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {action.shape}"
            )
        if not np.isfinite(action).all():
            raise ValueError("action contains NaN or infinite values")
        m, d = self.model, self.data
        com_before = self._sim.com_pos
        self._k += 1
        fallen = False
        if self.kinematic:
            pose, vel = self._ref.pose_velocity(self._k)
            pose = pose.copy()
            pose[:3] += self._offset
            d.qpos[:] = self._smap.qpos(pose)
            d.qvel[:] = self._smap.qvel(d.qpos, pose, vel)
            mujoco.mj_forward(m, d)
            fallen = bool(self._fall_contacts.any())
        else:
            self._actions.write_targets(action, d.ctrl)
            contacts, ones = self._fall_contacts, self._fall_ones
            for _ in range(self.substeps):
                mujoco.mj_step(m, d)
                fallen = fallen or contacts.dot(ones) > 0.0  # dot: no Python-level reduction
            # mj_step leaves kinematics of the state it started from; bring them up to date.
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_sensorVel(m, d)
        sim = self._sim
        sim.read(d)
        valid = self._is_valid()

        cycle = self._ref.cycle(self._k)
        if cycle != self._cycle:  # re-sync the reference root's x, z to the character's
            self._cycle = cycle
            base = self._ref.row(self._k)[step_kernel.REF_ROOT_POS :][:3]
            root = sim.root_pos
            self._offset[[0, 2]] = root[[0, 2]] - base[[0, 2]]

        task = self._task_step(com_before, fallen)
        amp_obs = self._amp_obs()
        reward, terms = self._reward(fallen, task)
        clip_end = (
            self.end_at_clip_end
            and not self.motion.is_cyclic
            and self.time >= self.motion.duration - 1e-9
        )
        frame_cost = self._record_joints()
        strayed = self.pose_termination is not None and frame_cost > self.pose_termination
        terminated = bool(fallen or not valid or clip_end or strayed)
        truncated = bool(self._k >= self.horizon_steps and not terminated)

        info = self._base_info(valid, fallen, amp_obs)
        info.update(terms)
        if (terminated or truncated) and self.episode_metrics:
            n = self._k + 1  # samples, the reset's included
            info["dtw_cost"] = float(self._dtw[0, n]) + MISSING_STEP_COST * max(
                0, self._dtw_size - n
            )
            info["pose_error"] = self._aligned_cost / n
        if (terminated or truncated) and self.start_bins:  # for the learner's start weights
            bins, duration = self.start_bins, self.motion.duration
            info["start_bin"] = start_bin(self._ref.t0, duration, bins)
            info["end_bin"] = start_bin(self._ref.time(self._k), duration, bins)
            info["failed"] = bool(fallen or strayed)
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, truncated, info

    # -- pieces ------------------------------------------------------------------------------

    def _is_valid(self) -> bool:
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            return False  # MuJoCo reset the state after a diverging step
        return bool(self._sim.peak_velocity <= termination.VELOCITY_LIMIT)  # False for NaN

    def _record_joints(self) -> float:
        """Pose samples of character and reference into the episode's running DTW; the
        step's time-aligned frame cost (0 without episode metrics)."""
        if not self.episode_metrics:
            return 0.0
        if self._k == 0:
            self._aligned_cost = 0.0
        cost = step_kernel.dtw_append(
            self._dtw[0], self._dtw[1], self._dtw_samples[0], self._dtw_samples[1], self._k,
            self._sim.joint_pos, self._ref.row(self._k), self._offset,
        )  # fmt: skip
        self._aligned_cost += cost
        return cost

    def _imitation_errors(self) -> dict[str, float]:
        self._sim.imitation_errors(self._ref.row(self._k), self._offset, self._errors)
        return dict(zip(step_kernel.ERRORS, self._errors.tolist(), strict=True))

    def _amp_obs(self) -> np.ndarray:
        """(s_t, s_{t−1}) features; this step's block becomes the previous one."""
        sim = self._sim
        sim.amp_block(self._amp_cur)
        out = np.empty(TRANSITION_SIZE, dtype=np.float32)
        dh = sim.heading - self._amp_prev_heading
        step_kernel.amp_transition(self._amp_cur, self._amp_prev, dh, sim.turned, out)
        self._amp_cur, self._amp_prev = self._amp_prev, self._amp_cur
        self._amp_prev_heading = sim.heading
        return out

    def _observation(self) -> np.ndarray:
        space = self.observation_space
        obs = np.empty(space.shape, dtype=np.float32)
        start = 0
        if self.phase_input:
            obs[0] = self.phase
            start = 1
        self._sim.observation(obs, start, self.world_root)
        if self.goal_size:
            obs[-self.goal_size :] = self._goal()
        return np.minimum(np.maximum(obs, space.low), space.high)

    def simulated_state(self) -> CharacterState:
        """The simulated character at the current step."""
        return self._sim.state()

    # -- snapshots (mimic.learn.snapshot: exact resume of a running episode) ---------------------

    _STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # enough for bitwise-identical stepping

    def get_state(self) -> dict[str, Any]:
        """The running episode as numbers (np_random is the caller's to save). The reference
        is recomputed from (t0, heading); its per-step values do not depend on batching."""
        if self._ref is None:
            raise RuntimeError("call reset() before get_state()")
        m, d, k = self.model, self.data, self._k
        physics = np.empty(mujoco.mj_stateSize(m, self._STATE))
        mujoco.mj_getState(m, d, physics, self._STATE)
        state = {
            "physics": physics,
            "badqacc": int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number),
            "t0": self._ref.t0,
            "heading": self._ref.heading_angle,
            "k": k,
            "cycle": self._cycle,
            "offset": self._offset.copy(),
            "amp_prev": self._amp_prev.copy(),
            "amp_prev_heading": self._amp_prev_heading,
            **self._task_state(),
        }
        if self.episode_metrics:
            state["dtw_frontier"] = self._dtw[:, : k + 2].copy()
            state["dtw_samples"] = self._dtw_samples[:, : k + 1].copy()
            state["aligned_cost"] = self._aligned_cost
        return state

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Continue the episode of get_state() (after any reset of this env)."""
        m, d = self.model, self.data
        self._ref = ReferenceTrack(
            self.motion, self.control_dt, float(state["t0"]), float(state["heading"])
        )
        mujoco.mj_setState(m, d, np.asarray(state["physics"], dtype=float), self._STATE)
        d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = int(state["badqacc"])
        mujoco.mj_forward(m, d)
        self._sim.read(d)
        self._k, self._cycle = int(state["k"]), int(state["cycle"])
        self._offset = np.array(state["offset"], dtype=float)
        self._amp_prev[:] = state["amp_prev"]
        self._amp_prev_heading = float(state["amp_prev_heading"])
        if self.episode_metrics:
            n = self._k + 2
            self._dtw[:, :n] = dtw_frontier(state)
            self._dtw_samples[:, : n - 1] = state["dtw_samples"]
            self._aligned_cost = float(state["aligned_cost"])
        self._set_task_state(state)

    def _task_state(self) -> dict[str, Any]:
        return {}

    def _set_task_state(self, state: Mapping[str, Any]) -> None:
        """Restore what _task_state saved."""

    @property
    def time(self) -> float:
        """Reference time (s) of the current step."""
        return self._ref.time(self._k)

    @property
    def phase(self) -> float:
        return self._ref.phase(self._k)

    def _base_info(self, valid: bool, fallen: bool, amp_obs: np.ndarray) -> dict[str, Any]:
        return {
            "time": self.time,
            "phase": self.phase,
            "valid": bool(valid),
            "fallen": bool(fallen),
            "amp_obs": amp_obs,
        }

    def reference_state(self) -> CharacterState:
        """The reference character at the current step."""
        return self._ref.state(self._k).translated(self._offset)

    def reference_qpos(self) -> np.ndarray:
        pose, _ = self._ref.pose_velocity(self._k)
        pose = pose.copy()
        pose[:3] += self._offset
        return self._smap.qpos(pose)

    # -- rendering ---------------------------------------------------------------------------

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=... to make")
            return None
        if self._ref is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human":
            if self._viewer is None:
                self._viewer = HumanViewer(self.model, self.data)
            self._viewer.sync()
            return None
        if self._renderer is None:
            self._renderer = SceneRenderer(
                self.model, self._settings, int(self.character.body_ids[0])
            )
        ghost = self.reference_qpos() if self.render_ghost else None
        return self._renderer.render(self.data, ghost)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
