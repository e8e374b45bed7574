"""GAE(γ, λ) advantages and TD(λ) value targets (thesis eq. 1.5 and 1.8).

Samples are time-ordered per env, episodes back to back. Two flags per step say how the
step ended:

* `terminated`: the MDP ended (a fall). Nothing follows, so V(s') = 0.
* `episode_end`: the episode ended for any reason — terminated, a time limit, or the cut at
  the end of a rollout. The recursion does not run across it; for a truncation the value of
  the next state is still bootstrapped, because the task itself had not ended.

    δ_t = r_t + γ·(1 - terminated_t)·V(s'_t) - V(s_t)
    Â_t = δ_t + γλ·(1 - episode_end_t)·Â_{t+1}                 = Σ_l (γλ)^l δ_{t+l}   (1.8)
    R_t(λ) = Â_t + V(s_t)                                                            (1.5)
"""

import numpy as np


def gae_advantages(
    rewards: np.ndarray,
    values: np.ndarray,
    next_values: np.ndarray,
    terminated: np.ndarray,
    episode_end: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(advantages Â, TD(λ) targets R) as float64 arrays of the input length."""
    n = len(rewards)
    for name, arr in (
        ("values", values),
        ("next_values", next_values),
        ("terminated", terminated),
        ("episode_end", episode_end),
    ):
        if len(arr) != n:
            raise ValueError(f"{name} has {len(arr)} entries, rewards has {n}")
    if np.any(terminated.astype(bool) & ~episode_end.astype(bool)):
        raise ValueError("a terminated step must also be marked as an episode end")
    r = rewards.astype(np.float64)
    v = values.astype(np.float64)
    alive = 1.0 - terminated.astype(np.float64)
    carry = 1.0 - episode_end.astype(np.float64)
    delta = r + gamma * alive * next_values.astype(np.float64) - v
    adv = np.zeros(n, dtype=np.float64)
    running = 0.0
    for t in range(n - 1, -1, -1):
        running = delta[t] + gamma * lam * carry[t] * running
        adv[t] = running
    return adv, adv + v
