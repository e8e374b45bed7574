"""`mimic/SimEnv-v0`: a Gymnasium env stepping a learned dynamics model (docs/offline/README.md §4).

reset: the real env's reset (its reset distribution: a random clip time), and the next
    ensemble member in turn (reset count mod N) unless `member` fixes one.
step: s' = P̂_member(s, a); where the observation carries the clip phase, the phase is set
    from the clock (it is known, not learned). Ends, from the predicted state alone
    (model_termination.py): terminated when a fall body's shape is below the ground or a
    velocity exceeds 100 (or the prediction is not finite); truncated at the horizon.
reward: 0, or −cost(s, a, s') when a cost callable is given.
info: "bonus" b(s, a) (the ensemble's disagreement), "member", "fallen", "valid".
"""

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from mimic.envs.reference import ReferenceTrack
from mimic.learn.env_factory import make_env
from mimic.offline.dynamics import Ensemble, disagreement
from mimic.offline.model_termination import GROUND_TOLERANCE, PredictedTermination


class SimEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(
        self,
        ensemble: str,
        env_id: str | None = None,
        env_kwargs: dict[str, Any] | None = None,
        member: int | None = None,
        horizon: float | None = None,
        cost: Callable[[np.ndarray, np.ndarray, np.ndarray], float] | None = None,
        ground_tolerance: float = GROUND_TOLERANCE,
    ):
        self.model, state = Ensemble.load(ensemble)
        spec = state.get("env") or {}
        if isinstance(spec, str):
            import json

            spec = json.loads(spec)
        env_id = env_id or spec.get("id")
        if env_id is None:
            raise ValueError(f"{ensemble}: names no env; pass env_id")
        kwargs = dict(spec.get("kwargs", {}) if env_kwargs is None else env_kwargs)
        if horizon is not None:
            kwargs["horizon"] = horizon
        self.real = make_env(env_id, kwargs)
        base = self.real.unwrapped
        self.observation_space = self.real.observation_space
        self.action_space = self.real.action_space
        if self.observation_space.shape != (self.model.obs_dim,):
            raise ValueError(
                f"{ensemble}: models predict {self.model.obs_dim} numbers, {env_id} observes "
                f"{self.observation_space.shape}"
            )
        if member is not None and not 0 <= member < len(self.model):
            raise ValueError(f"member must be in 0..{len(self.model) - 1}, got {member}")
        self.fixed_member = member
        self.horizon_steps = int(base.horizon_steps)
        self.detector = PredictedTermination(self.real, ground_tolerance)
        self.cost = cost
        self._resets = 0
        self._obs: np.ndarray | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(2**31))
        obs, info = self.real.reset(seed=seed, options=options)
        n = len(self.model)
        self.member = self.fixed_member if self.fixed_member is not None else self._resets % n
        self._resets += 1
        self._k = 0
        base = self.real.unwrapped
        self._clock = (
            ReferenceTrack(base.motion, base.control_dt, float(info["time"]))
            if self.detector.phase
            else None
        )
        self._obs = np.asarray(obs, dtype=np.float32)
        info = {"bonus": 0.0, "member": self.member, "fallen": False, "valid": True,
                "time": info["time"]}  # fmt: skip
        return self._obs.copy(), info

    @torch.no_grad()
    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=np.float32), self.action_space.low,
                    self.action_space.high)  # fmt: skip
        s = torch.as_tensor(self._obs)[None]
        a_t = torch.as_tensor(a)[None]
        nxt = self.model.next_state(s, a_t, self.member)[0].numpy()
        bonus = float(disagreement(self.model, s, a_t)[0])
        self._k += 1
        if self._clock is not None:
            nxt[0] = self._clock.phase(self._k)
        finite = bool(np.isfinite(nxt).all())
        space = self.observation_space
        nxt = np.clip(np.nan_to_num(nxt), space.low, space.high).astype(np.float32)
        fallen = bool(self.detector.fallen(nxt))
        valid = finite and not bool(self.detector.invalid(nxt))
        terminated = fallen or not valid
        truncated = self._k >= self.horizon_steps and not terminated
        reward = 0.0 if self.cost is None else -float(self.cost(self._obs, a, nxt))
        self._obs = nxt
        info = {"bonus": bonus, "member": self.member, "fallen": fallen, "valid": valid}
        return nxt.copy(), reward, terminated, truncated, info

    def close(self) -> None:
        self.real.close()
