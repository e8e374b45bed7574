"""The `synthetic` job: a small, deterministic optimisation for testing and diagnosing the service.

It is not a learner: it fits a linear least-squares problem by minibatch SGD so that a job
does real CPU work in steps, logs metrics, checkpoints and resumes exactly, the way a
training run does, without MuJoCo or a policy. Service tests use it for cancel, worker
kill -9 and resume; operators can submit it to check a deployment end to end.

Problem (fixed by `seed`): A ~ N(0, 1)^(rows x dim), w* ~ N(0, 1)^dim, b = A w* + 0.1 eps.
Step k (k = 1..steps) does `work` SGD updates w <- w - lr * A_B^T (A_B w - b_B) / |B| on
minibatches B drawn from a generator seeded by (seed, k), so a resumed run repeats the
uninterrupted one bit for bit. Logged per step: loss = mean((A w - b)^2) and grad_norm.
"""

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from mimic.atomic import save_atomic
from mimic.errors import field_error

MAX_PROBLEM_NUMBERS = 1 << 24


class SyntheticConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    steps: int = Field(200, ge=1, le=10_000_000, description="number of logged steps")
    work: int = Field(20, ge=1, le=100_000, description="SGD updates per step (CPU per step)")
    checkpoint_every: int = Field(20, ge=1, le=10_000_000, description="steps between checkpoints")
    rows: int = Field(2048, ge=8, le=1_000_000)
    dim: int = Field(64, ge=1, le=4096)
    batch: int = Field(64, ge=1, le=65_536)
    lr: float = Field(0.01, gt=0, le=1.0)
    seed: int = Field(0, ge=0, le=2**32 - 1)

    @model_validator(mode="after")
    def _problem_fits(self):
        if self.rows * self.dim > MAX_PROBLEM_NUMBERS:  # A is rows × dim float64
            raise field_error(
                ("rows",),
                f"rows × dim = {self.rows * self.dim:,} numbers; at most "
                f"{MAX_PROBLEM_NUMBERS:,} ({MAX_PROBLEM_NUMBERS * 8 >> 20} MiB)",
                self.rows,
            )
        return self


def _problem(config: SyntheticConfig) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(config.seed)
    a = rng.standard_normal((config.rows, config.dim))
    w_true = rng.standard_normal(config.dim)
    b = a @ w_true + 0.1 * rng.standard_normal(config.rows)
    return a, b


def _sgd_step(
    config: SyntheticConfig, a: np.ndarray, b: np.ndarray, w: np.ndarray, step: int
) -> tuple[np.ndarray, float]:
    rng = np.random.default_rng([config.seed, step])
    grad = np.zeros_like(w)
    for _ in range(config.work):
        idx = rng.integers(0, config.rows, config.batch)
        ab = a[idx]
        grad = ab.T @ (ab @ w - b[idx]) / config.batch
        w = w - config.lr * grad
    return w, float(np.linalg.norm(grad))


def run(config: SyntheticConfig, ctx) -> dict:
    import torch

    from mimic.runs.context import JobStopped

    run_dir = ctx.run_dir
    run_dir.path.mkdir(parents=True, exist_ok=True)
    a, b = _problem(config)
    w = np.zeros(config.dim)
    start = 1
    latest = run_dir.latest_checkpoint()
    if latest is not None:
        state = torch.load(latest, weights_only=True)
        w = state["w"].numpy().copy()
        start = int(state["step"]) + 1
        run_dir.resume_wall_time(float(state["wall_time"]))
        run_dir.truncate_metrics_after(int(state["step"]))
    else:
        run_dir.truncate_metrics_after(0)  # a fresh start: nothing of an earlier attempt stays

    def save(step: int) -> None:
        path = run_dir.checkpoint_path(step)
        state = {"w": torch.from_numpy(w), "step": step, "wall_time": run_dir.wall_time()}
        save_atomic(path, lambda tmp: torch.save(state, tmp))
        run_dir.mark_latest(path)

    loss = float(np.mean((a @ w - b) ** 2))
    for step in range(start, config.steps + 1):
        w, grad_norm = _sgd_step(config, a, b, w, step)
        loss = float(np.mean((a @ w - b) ** 2))
        run_dir.log_metrics(step, {"loss": loss, "grad_norm": grad_norm})
        ctx.progress(step, config.steps, "steps")
        stopping = ctx.should_stop()  # read once: SIGTERM may arrive between two reads
        if stopping or step % config.checkpoint_every == 0 or step == config.steps:
            save(step)
        if stopping and step < config.steps:
            raise JobStopped(f"stopped after step {step}")
    return {"steps": config.steps, "loss": loss}
