"""Batched humanoid envs: N characters of one env id in one process, as a Gymnasium VectorEnv
(`gymnasium.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point")`).

Same numbers as N single envs: the physics of all N is MuJoCo's `mujoco.batch.Batch`, which
keeps each slot as its mjSTATE_INTEGRATION row and steps the rows on its C thread pool with
results bit-identical to mj_step on one MjData per slot (`mujoco.rollout` is not: it hands
back mjSTATE_FULLPHYSICS, without the solver's warm start, so the next step would start the
constraint solver elsewhere). One `rollout` call per control step runs the `substeps` mj_steps
and records the sensors after each (the fall contacts of the state each substep started
from); `forward` to mjSTAGE_VEL then gives the kinematics, COM and velocity sensors of the
new state that the single env computes with mj_kinematics, mj_comPos, mj_comVel,
mj_sensorVel. The per-step math is step_kernel's, looped over the slots in compiled code
(vector_kernel.py). A masked step (`step(actions, active=mask)`) hands the batch's calls and
the compiled loops the active slots' ids: the other rows are not loaded, let alone stepped.
Resets, set_state and the heading goal's redraws are per slot: a slot is reset by one single
env of the same options (`engine`) seeded with that slot's generator, and its state taken
over as `get_state()` gives it.

Autoreset: AutoresetMode.SAME_STEP, as SyncVectorEnv's (and as mimic/learn/env_slots.py
resets): a slot whose episode ends is reset within the same step(); the returned observation
and top-level info are the new episode's, `info["final_obs"]` and `info["final_info"]` (with
their masks) the ended one's.
"""

import json
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from mujoco import batch as mjbatch

from mimic.envs import step_kernel as sk
from mimic.envs import termination
from mimic.envs import vector_kernel as vk
from mimic.envs.amp_features import POSE_BLOCK, TRANSITION_SIZE, VEL_BLOCK
from mimic.envs.base import HumanoidEnv
from mimic.envs.reset_options import start_bin
from mimic.eval.pose_error import MISSING_STEP_COST

BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_NUMBER = 1  # Batch.warning[..., w] is (lastinfo, number)


class HumanoidVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}
    env_class: type[HumanoidEnv] = HumanoidEnv

    def __init__(self, num_envs: int = 1, nthread: int = 1, **kwargs):
        """num_envs slots of env_class(**kwargs); nthread: MuJoCo threads, the caller's
        included (0: all CPUs). Not for kinematic replays or rendering (use the single env)."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        if kwargs.get("kinematic") or kwargs.get("render_mode") is not None:
            raise ValueError("the batched env neither replays kinematically nor renders")
        self.engine = e = self.env_class(**kwargs)
        self.num_envs = n = num_envs
        self.render_mode = None
        self.single_observation_space = e.observation_space
        self.single_action_space = e.action_space
        self.observation_space = batch_space(e.observation_space, n)
        self.action_space = batch_space(e.action_space, n)
        self.substeps, self.dt = e.substeps, e.control_dt
        self.motion = e.motion

        self.batch = b = mjbatch.Batch(e.model, n, nthread)
        self._ctrl, self._qpos, self._qvel = b.bind("ctrl"), b.bind("qpos"), b.bind("qvel")
        derived = ("xpos", "xipos", "xmat", "sensordata", "subtree_com")
        self._derived = [b.bind(name) for name in derived]
        self._sensordata = self._derived[3]
        m = e.model
        fall = [f"fall_{e.character.skeleton.joints[j].name}" for j in e.fall_bodies]
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name) for name in fall]
        self._fall = m.sensor_adr[ids].astype(np.int64)  # the fall bodies' contact counts
        self._fall_ones = np.ones(len(self._fall))
        self._rec = np.empty((n, self.substeps, m.nsensordata))  # a step's sensors, by slot

        sim = e._sim  # the constants of the per-step kernels (body ids, AMP layout, ...)
        self._sim = sim
        j = sim.joint_pos.shape[0]
        self.joint_pos, self.body_pos = np.zeros((n, j, 3)), np.zeros((n, j, 3))
        self.body_rot = np.zeros((n, j, 3, 3))
        self.body_vel, self.body_angvel = np.zeros((n, j, 3)), np.zeros((n, j, 3))
        self.local_rot, self.local_angvel = np.zeros((n, j - 1, 3, 3)), np.zeros((n, j - 1, 3))
        self.root_vel, self.misc = np.zeros((n, 3)), np.zeros((n, sk.MISC_SIZE))

        # per slot: episode bookkeeping, as HumanoidEnv keeps it for its one character
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._refs: list = [None] * n
        self._t0, self._k, self._cycle = np.zeros(n), np.zeros(n, np.int64), np.zeros(n, np.int64)
        self._offset = np.zeros((n, 3))
        self._amp_cur = np.zeros(POSE_BLOCK + VEL_BLOCK)
        self._amp_prev = np.zeros((n, POSE_BLOCK + VEL_BLOCK))
        self._amp_prev_heading = np.zeros(n)
        h = e.horizon_steps
        self._metrics = e.episode_metrics
        if self._metrics:
            self._dtw = np.full((n, 2, h + 2), np.inf)  # per slot: the frontier row, column
            self._dtw_samples = np.zeros((n, 2, h + 1, j, 3))
            self._aligned = np.zeros(n)
        self._all = np.arange(n)
        self._failed = np.zeros(n, bool)  # the last step fell or strayed (for start_bin/failed)
        self._last_obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._started = False

    # -- hooks for the concrete envs (the single env's _reward/_task_step/_goal, batched) ----

    def _load_task(self, i: int, state: Mapping[str, Any]) -> None:
        """Slot i's goal from a single env's get_state()."""

    def _task_state(self, i: int) -> dict[str, Any]:
        return {}

    # Over the slots `ids` of a step: their arrays have one row per slot of ids.

    def _task_step(self, ids, com_before, fallen) -> dict[str, np.ndarray]:
        return {}

    def _goal(self, ids: np.ndarray) -> np.ndarray:
        return np.zeros((ids.size, 0))

    def _reward(self, ids, fallen, rows, task) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        raise NotImplementedError

    # -- episodes --------------------------------------------------------------------------------

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options=None):
        """Seeds as SyncVectorEnv's: an int s gives slot i the seed s + i, a list one per slot
        (None: continue that slot's generator). options go to every slot's reset, but
        `reset_mask` (a bool array), which picks the slots to reset."""
        n = self.num_envs
        seeds = [seed + i for i in range(n)] if isinstance(seed, int) else seed
        seeds = [None] * n if seeds is None else list(seeds)
        if len(seeds) != n:
            raise ValueError(f"need {n} seeds, got {len(seeds)}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(n, bool)), dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"reset_mask must have shape ({n},)")
        if not self._started and not mask.all():
            raise ValueError("the first reset must reset every slot")
        self._started = True
        obs = self._last_obs.copy()
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            obs[i], info = self._reset_slot(int(i), seeds[i], options or None)
            infos = self._add_info(infos, info, int(i))
        self._last_obs = obs
        return obs.copy(), infos

    def _reset_slot(self, i: int, seed: int | None = None, options=None):
        e = self.engine
        e.np_random = self._rngs[i]  # continue slot i's stream (None: from entropy, as a new env)
        obs, info = e.reset(seed=seed, options=options)
        self._rngs[i] = e.np_random
        self._load(i)
        return obs, info

    def _load(self, i: int) -> None:
        """Take over the engine's episode as slot i."""
        e = self.engine
        state = e.get_state()
        self.batch.state[i] = state["physics"]
        self.batch.warning[i] = 0  # as mj_resetData leaves them; the env reads one counter
        self.batch.warning[i, BADQACC, _NUMBER] = state["badqacc"]
        self._refs[i] = e._ref  # its per-step values do not depend on who asks
        self._t0[i], self._k[i], self._cycle[i] = state["t0"], state["k"], state["cycle"]
        self._offset[i] = state["offset"]
        self._amp_prev[i] = state["amp_prev"]
        self._amp_prev_heading[i] = state["amp_prev_heading"]
        self.misc[i] = e._sim.misc  # the COM the next step's task reward starts from
        if self._metrics:
            m = state["k"] + 2
            self._dtw[i, :, :m] = state["dtw_frontier"]
            self._dtw_samples[i, :, : m - 1] = state["dtw_samples"]
            self._aligned[i] = state["aligned_cost"]
        self._load_task(i, state)

    def set_start_weights(self, weights) -> None:
        """Every slot's later resets draw their start by these bin weights (HumanoidEnv's)."""
        self.engine.set_start_weights(weights)

    def get_state(self, i: int) -> dict[str, Any]:
        """Slot i's running episode in HumanoidEnv.get_state()'s format (a single env can
        set_state it), plus "np_random": the slot generator's state as JSON."""
        ref, k = self._refs[i], int(self._k[i])
        if ref is None:
            raise RuntimeError("call reset() before get_state()")
        state = {
            "physics": self.batch.state[i].copy(),
            "badqacc": int(self.batch.warning[i, BADQACC, _NUMBER]),
            "t0": ref.t0,
            "heading": ref.heading_angle,
            "k": k,
            "cycle": int(self._cycle[i]),
            "offset": self._offset[i].copy(),
            "amp_prev": self._amp_prev[i].copy(),
            "amp_prev_heading": float(self._amp_prev_heading[i]),
            "np_random": json.dumps(self._rngs[i].bit_generator.state),
            **self._task_state(i),
        }
        if self._metrics:
            state["dtw_frontier"] = self._dtw[i, :, : k + 2].copy()
            state["dtw_samples"] = self._dtw_samples[i, :, : k + 1].copy()
            state["aligned_cost"] = float(self._aligned[i])
        return state

    def set_state(self, i: int, state: Mapping[str, Any]) -> None:
        """Continue in slot i the episode of get_state() (of this env or of a single env)."""
        self.engine.set_state(state)
        self._load(i)
        if "np_random" in state:
            rng = np.random.default_rng()
            rng.bit_generator.state = json.loads(state["np_random"])
            self._rngs[i] = rng

    # -- step ------------------------------------------------------------------------------------

    def step(self, actions, active=None):
        """active: a bool (num_envs,) mask of the slots to advance (None: all). A slot left out
        is untouched, as if this step had not happened to it (physics, reference step, DTW,
        AMP previous state, goal, generator); in the results its row of the observations is
        the last returned one, its reward 0, terminated and truncated False and its info masks
        False; its row of actions is ignored."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        ids = self._stepped(active)
        a = np.asarray(actions, dtype=float)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a[ids]).all():
            raise ValueError("actions contain NaN or infinite values")
        acts = self.engine._actions
        vk.targets(ids, a, acts.mean, acts.half_range, acts._sph[:, 0], acts._rev, self._ctrl)
        com_before = self.misc[ids, sk.MISC_COM : sk.MISC_COM + 3]
        fallen = self._physics(ids)
        self._read(ids)
        e = self.engine
        valid = (self.batch.warning[ids, BADQACC, _NUMBER] == 0) & (
            self.misc[ids, sk.MISC_PEAK_VELOCITY] <= termination.VELOCITY_LIMIT
        )
        self._k[ids] += 1
        k = self._k[ids]
        t = self._t0[ids] + k * self.dt
        # this step's reference rows: a look-up per slot (a new chunk of steps now and then)
        rows = np.stack([self._refs[i].row(int(s)) for i, s in zip(ids, k, strict=True)])
        if self.motion.is_cyclic:  # at a cycle wrap, re-sync the reference root's x, z
            cycle = np.floor(t / self.motion.duration).astype(np.int64)
            for r in np.flatnonzero(cycle != self._cycle[ids]):
                base = rows[r, sk.REF_ROOT_POS : sk.REF_ROOT_POS + 3]
                root = self.misc[ids[r], sk.MISC_ROOT : sk.MISC_ROOT + 3]
                self._offset[ids[r], [0, 2]] = root[[0, 2]] - base[[0, 2]]
            self._cycle[ids] = cycle

        task = self._task_step(ids, com_before, fallen)
        amp_obs = np.empty((ids.size, TRANSITION_SIZE), dtype=np.float32)
        sim = self._sim
        vk.amp_transitions(
            ids, self.joint_pos, self.body_pos, self.body_rot, self.body_angvel, self.local_rot,
            self.local_angvel, self.root_vel, self._qpos[:, sim.revolute_qpos],
            self._qvel[:, sim.revolute_dof], self.misc, sim.local_root_amp, *sim._amp,
            sim.turned, self._amp_cur, self._amp_prev, self._amp_prev_heading, amp_obs,
        )  # fmt: skip
        reward, terms = self._reward(ids, fallen, rows, task)
        clip_end = np.zeros(ids.size, bool)
        if e.end_at_clip_end and not self.motion.is_cyclic:
            clip_end = t >= self.motion.duration - 1e-9
        strayed = np.zeros(ids.size, bool)
        if self._metrics:
            cost = np.empty(ids.size)
            vk.dtw_steps(
                ids, self._dtw, self._dtw_samples, k, self.joint_pos, rows, self._offset,
                self._aligned, cost,
            )  # fmt: skip
            if e.pose_termination is not None:
                strayed = cost > e.pose_termination
        terminated = fallen | ~valid | clip_end | strayed
        self._failed[ids] = fallen | strayed
        truncated = (k >= e.horizon_steps) & ~terminated

        info = {
            "time": t,
            "phase": self._phase(t),
            "valid": valid,
            "fallen": fallen,
            "amp_obs": amp_obs,
            **terms,
        }
        return self._results(ids, self._observation(ids, t), reward, terminated, truncated, info)

    def _stepped(self, active) -> np.ndarray:
        """The ids of the slots a step advances, in order."""
        if active is None:
            return self._all
        mask = np.asarray(active)
        if mask.dtype != bool or mask.shape != (self.num_envs,):
            raise ValueError(f"active must be a bool array of shape ({self.num_envs},)")
        if not mask.any():
            raise ValueError("active selects no slot")
        return np.flatnonzero(mask)

    def _physics(self, ids: np.ndarray) -> np.ndarray:
        """The slots' substeps; whether each touched the ground with a fall body."""
        b = self.batch
        sel = None if ids.size == self.num_envs else ids  # the others' rows are not loaded
        rows, warnings = b.state[ids], b.warning[ids]
        out = {"sensordata": self._rec[: ids.size]}
        rec = b.rollout(self.substeps, record=("sensordata",), ids=sel, out=out)["sensordata"]
        fallen = ((rec[:, :, self._fall] @ self._fall_ones) > 0.0).any(axis=1)
        # A rollout stops a slot whose warning counters rise, mj_step goes on (after e.g. a bad
        # qvel it resets the state): those slots again, one mj_step at a time, as the single env.
        risen = (b.warning[ids, :, _NUMBER] > warnings[:, :, _NUMBER]).any(axis=1)
        for r in np.flatnonzero(risen):
            i = int(ids[r])
            b.state[i], b.warning[i] = rows[r], warnings[r]
            hit = False
            for _ in range(self.substeps):
                b.step(ids=[i], nstep=1)
                hit = hit or self._sensordata[i, self._fall] @ self._fall_ones > 0.0
            fallen[r] = hit
        b.forward(ids=sel, stage=mujoco.mjtStage.mjSTAGE_VEL)
        return fallen

    def _read(self, ids: np.ndarray) -> None:
        sim = self._sim
        vk.read_states(
            ids, *self._derived, self._qvel,
            sim.body_ids, sim.parents, sim.velocity_sensors, sim.root_dof, sim.mass_fraction,
            self.joint_pos, self.body_pos, self.body_rot, self.body_vel, self.body_angvel,
            self.local_rot, self.local_angvel, self.root_vel, self.misc,
        )  # fmt: skip

    def _phase(self, t: np.ndarray) -> np.ndarray:
        length = self.motion.duration
        if self.motion.is_cyclic:
            return (t - np.floor(t / length) * length) / length
        return np.minimum(np.maximum(t, 0.0), length) / length

    def _observation(self, ids: np.ndarray, t: np.ndarray) -> np.ndarray:
        e = self.engine
        space = self.single_observation_space
        obs = np.empty((ids.size, *space.shape), dtype=np.float32)
        start = 1 if e.phase_input else 0
        if e.phase_input:
            obs[:, 0] = self._phase(t)
        vk.observations(
            ids, self.joint_pos, self.body_pos, self.body_rot, self.body_vel, self.body_angvel,
            self.misc, e.world_root, obs, start,
        )  # fmt: skip
        if e.goal_size:
            obs[:, -e.goal_size :] = self._goal(ids)
        return np.minimum(np.maximum(obs, space.low), space.high)

    def _results(self, ids, obs, reward, terminated, truncated, info):
        """The stepped slots' results in rows of the whole batch; the ended ones reset."""
        stepped = np.zeros(self.num_envs, bool)
        stepped[ids] = True
        if ids.size < self.num_envs:  # the slots left out: their last observation, zeros
            obs = np.where(stepped[:, None], self._rows_of(ids, obs), self._last_obs)
            reward, terminated, truncated = (
                self._rows_of(ids, x) for x in (reward, terminated, truncated)
            )
            info = {key: self._rows_of(ids, value) for key, value in info.items()}
        ended = terminated | truncated
        infos = {}
        for key, value in info.items():
            infos[key], infos[f"_{key}"] = value, stepped.copy()
        if ended.any():
            infos = self._autoreset(obs, info, ended, stepped, infos)
        self._last_obs = obs
        return obs.copy(), reward, terminated, truncated, infos

    def _rows_of(self, ids, value: np.ndarray) -> np.ndarray:
        """value, a row per slot of ids, as those rows of a batch's array of zeros."""
        whole = np.zeros((self.num_envs, *value.shape[1:]), value.dtype)
        whole[ids] = value
        return whole

    def _autoreset(self, obs, info, ended, stepped, infos) -> dict[str, Any]:
        """SAME_STEP: ended slots' last step into final_obs/final_info, then reset them."""
        final = {}
        for key, value in info.items():
            last, kept = np.zeros_like(value), value.copy()
            last[ended], kept[ended] = value[ended], 0
            final[key], final[f"_{key}"] = last, ended.copy()
            infos[key], infos[f"_{key}"] = kept, stepped & ~ended  # the resets fill these in
        if self._metrics:  # the episode metrics of the ended slots (HumanoidEnv.step)
            n = self._k + 1
            d = self._dtw[np.arange(self.num_envs), 0, n]
            missing = MISSING_STEP_COST * np.maximum(0, self.engine._dtw_size - n)
            final["dtw_cost"] = np.where(ended, d + missing, 0.0)
            final["pose_error"] = np.where(ended, self._aligned / n, 0.0)
            final["_dtw_cost"], final["_pose_error"] = ended.copy(), ended.copy()
        if bins := self.engine.start_bins:  # the single env's start_bin, end_bin and failed
            duration, ends = self.motion.duration, self._t0 + self._k * self.dt
            for key, times in (("start_bin", self._t0), ("end_bin", ends)):
                of_slot = np.array([start_bin(float(t), duration, bins) for t in times], dtype=int)
                final[key] = np.where(ended, of_slot, 0)
                final[f"_{key}"] = ended.copy()
            final["failed"] = ended & self._failed
            final["_failed"] = ended.copy()
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(ended):
            final_obs[i] = obs[i].copy()
            obs[i], reset_info = self._reset_slot(int(i))
            infos = self._add_info(infos, reset_info, int(i))
        for key in [k for k in info if not infos[f"_{k}"].any()]:  # every stepped slot ended
            del infos[key], infos[f"_{key}"]
        infos["final_obs"], infos["_final_obs"] = final_obs, ended.copy()
        infos["final_info"], infos["_final_info"] = final, ended.copy()
        return infos

    def close_extras(self, **kwargs) -> None:
        self.engine.close()
