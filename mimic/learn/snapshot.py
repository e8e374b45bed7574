"""Exact snapshots of a running env, so a resumed run continues its episodes bit for bit.

An env may define `get_state() -> dict` / `set_state(dict)` on its unwrapped class
(values: numpy arrays, numbers, strings). For Gymnasium's own MuJoCo envs (whose state is
the simulator's) the snapshot is MuJoCo's full integration state (mj_getState with
mjSTATE_INTEGRATION, which the MuJoCo docs call sufficient for bitwise-reproducible
stepping), the env's np_random state and the TimeLimit wrapper's step count. Any other
env raises SnapshotUnsupported; the rollout then starts fresh episodes every iteration.
"""

import json
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv


class SnapshotUnsupported(RuntimeError):
    pass


def _wrappers(env: gym.Env):
    while True:
        yield env
        if not hasattr(env, "env"):
            return
        env = env.env


def get_env_state(env: gym.Env) -> dict[str, Any]:
    u = env.unwrapped
    limits = {
        i: w._elapsed_steps for i, w in enumerate(_wrappers(env)) if hasattr(w, "_elapsed_steps")
    }
    state: dict[str, Any] = {
        "np_random": json.dumps(u.np_random.bit_generator.state),
        "elapsed_steps": json.dumps(limits),
    }
    if hasattr(u, "get_state") and hasattr(u, "set_state"):
        state["env"] = u.get_state()
        return state
    if isinstance(u, MujocoEnv):
        import mujoco

        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        buf = np.empty(mujoco.mj_stateSize(u.model, spec), dtype=np.float64)
        mujoco.mj_getState(u.model, u.data, buf, spec)
        state["mujoco"] = buf
        return state
    raise SnapshotUnsupported(f"{u} has no get_state/set_state and is not a Gymnasium MujocoEnv")


def set_env_state(env: gym.Env, state: dict[str, Any]) -> None:
    u = env.unwrapped
    u.np_random.bit_generator.state = json.loads(state["np_random"])
    limits = {int(k): v for k, v in json.loads(state["elapsed_steps"]).items()}
    for i, w in enumerate(_wrappers(env)):
        if i in limits:
            w._elapsed_steps = limits[i]
        if hasattr(w, "_has_reset"):
            w._has_reset = True  # OrderEnforcing: the restored episode is under way
    if "env" in state:
        u.set_state(state["env"])
    else:
        import mujoco

        mujoco.mj_setState(
            u.model, u.data, np.asarray(state["mujoco"]), mujoco.mjtState.mjSTATE_INTEGRATION
        )
        mujoco.mj_forward(u.model, u.data)
