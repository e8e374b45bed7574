"""Failure-weighted reference state initialisation: where in the clip episodes start.

BeyondMimic cuts a clip into 1 s bins and samples each episode's start by a moving average of
how often episodes fail in each bin, mixed with a uniform share so that every bin keeps being
tried; starts then gather where the policy still falls (for spinkick: the kick, not the
standing start). Our clips are short and cyclic (walk and spinkick last ~1.3 s; a 10 s episode
passes every bin many times), so an episode's start bin says little about where it fails;
what is counted is the bin the fall happened in, against the steps spent in each bin: a
per-bin hazard (falls per step). Per iteration: the envs report for every finished episode
its start and end bins, whether it failed and its length (`info["start_bin"]`,
`info["end_bin"]`, `info["failed"]`: mimic/envs/base.py); the steps an episode spent in each
bin follow from its start bin and length (cyclically, taking the start at its bin's
beginning); each bin with steps this iteration moves its hazard h_b toward falls_b / steps_b;
before the next iteration the sampler hands every env slot p_b = uniform/B + (1 − uniform)·
h_b/Σh (uniform while Σh = 0), which the envs' resets draw from (reset option
`start_weights`). The hazards are part of the checkpoint.
"""

from collections.abc import Iterable
from typing import Any

import numpy as np

from mimic.learn.config import StartWeightingConfig

# an ended episode: (start bin, end bin, failed, steps)
Episode = tuple[int, int, bool, int]


def bins_for(duration: float, bin_s: float) -> int:
    """Equal bins of about bin_s over a clip of `duration` seconds (at least one)."""
    return max(1, round(duration / bin_s))


class StartWeights:
    def __init__(self, cfg: StartWeightingConfig, bins: int, steps_per_bin: float):
        self.cfg, self.bins, self.steps_per_bin = cfg, bins, steps_per_bin
        self.hazard = np.zeros(bins)

    @classmethod
    def for_motion(cls, cfg: StartWeightingConfig, motion: str, control_hz: float):
        from mimic.motion import load_motion, motion_path

        duration = load_motion(motion_path(motion)).duration
        bins = bins_for(duration, cfg.bin_s)
        return cls(cfg, bins, duration / bins * control_hz)

    def probabilities(self) -> np.ndarray:
        """p_b: the next iteration's start probability of each bin."""
        uniform = np.full(self.bins, 1.0 / self.bins)
        total = self.hazard.sum()
        if total <= 0:
            return uniform
        u = self.cfg.uniform
        return u * uniform + (1.0 - u) * self.hazard / total

    def steps_in_bins(self, start: int, length: int) -> np.ndarray:
        """The steps an episode of `length` starting in bin `start` spent in each bin."""
        visited = (start + np.arange(length) // self.steps_per_bin).astype(int) % self.bins
        return np.bincount(visited, minlength=self.bins).astype(float)

    def update(self, episodes: Iterable[Episode]) -> dict[str, float]:
        """Fold in one iteration's finished episodes; returns the iteration's metrics (the
        share that failed, the largest start probability next)."""
        episodes = list(episodes)
        steps, falls = np.zeros(self.bins), np.zeros(self.bins)
        for start, end, failed, length in episodes:
            for b in (start, end):
                if not 0 <= b < self.bins:
                    raise ValueError(f"an episode reports bin {b}; the clip has {self.bins}")
            steps += self.steps_in_bins(start, length)
            falls[end] += bool(failed)
        seen = steps > 0
        d = self.cfg.decay
        self.hazard[seen] = d * self.hazard[seen] + (1 - d) * falls[seen] / steps[seen]
        failed = sum(bool(e[2]) for e in episodes)
        return {
            "start_failure_rate": failed / len(episodes) if episodes else float("nan"),
            "start_weight_max": float(self.probabilities().max()),
        }

    def state_dict(self) -> dict[str, Any]:
        return {"bins": self.bins, "hazard": self.hazard.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        hazard = np.asarray(state["hazard"], dtype=float)
        if int(state["bins"]) != self.bins or hazard.shape != (self.bins,):
            raise ValueError(
                f"start weights of {state['bins']} bins saved, this run has {self.bins}"
            )
        self.hazard = hazard.copy()
