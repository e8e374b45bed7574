"""MILO runs inside SimEnv: it logs the model and real-env metrics, resumes, and lowers the
cost it is given."""

import numpy as np
import torch

from mimic.jobs.context import JobContext
from mimic.jobs.rundir import RunDir
from mimic.offline.config import MiloConfig
from mimic.offline.dataset import OfflineDataset
from mimic.offline.dynamics import Ensemble
from mimic.offline.stages import run_milo_job

SMALL = {"hidden": [32], "value_hidden": [32], "init_std": 0.3, "learn_std": True}


def _config(dataset: str, ensemble: str, **over) -> MiloConfig:
    doc = {"dataset": dataset, "dynamics": ensemble, "expert": {"trajectories": 3},
           "discriminator": {"kind": "rff", "features": 256}, "samples_per_iter": 256,
           "num_envs": 4, "iterations": 3, "eval_every": 2, "eval_episodes": 1,
           "checkpoint_every": 1, "policy": SMALL}  # fmt: skip
    return MiloConfig.model_validate({**doc, **over})


def test_milo_logs_model_and_real_env_metrics_and_resumes(dataset_run, ensemble_run, tmp_path):
    ds, ens = str(dataset_run.latest_checkpoint()), str(ensemble_run.latest_checkpoint())
    run = RunDir(tmp_path / "milo")
    result = run_milo_job(_config(ds, ens, bc_warmstart_epochs=2, eval_every=3), JobContext(run))
    rows = run.read_metrics()
    assert [r["step"] for r in rows] == [0, 1, 2] and result["iterations"] == 3
    for key in ("ipm_return", "model_episode_length", "bonus_mean", "mmd2", "kl", "value_loss"):
        assert np.isfinite(rows[-1][key]), key
    assert {"eval_dtw_cost", "eval_length"} <= rows[0].keys() & rows[2].keys()
    assert "eval_length" not in rows[1]
    assert (run.evals / "bc_warmstart.json").exists()
    # a longer run on the same directory continues after the last checkpoint
    more = _config(ds, ens, bc_warmstart_epochs=2, eval_every=3, iterations=5)
    run_milo_job(more, JobContext(RunDir(run.path)))
    assert [r["step"] for r in run.read_metrics()] == [0, 1, 2, 3, 4]


def test_neural_discriminator_run(dataset_run, ensemble_run, tmp_path):
    cfg = _config(str(dataset_run.latest_checkpoint()), str(ensemble_run.latest_checkpoint()),
                  discriminator={"kind": "neural", "hidden": [16], "steps_per_iter": 3},
                  iterations=2)  # fmt: skip
    run = RunDir(tmp_path / "milo")
    run_milo_job(cfg, JobContext(run))
    assert {"disc_loss", "disc_accuracy", "ipm_return"} <= run.read_metrics()[-1].keys()


def test_a_tiny_run_lowers_its_cost(dataset_run, tmp_path):
    """Members that disagree in proportion to the action: the bonus cost is lowest for small
    actions, and MILO (λ = 1) finds that."""
    data = OfflineDataset.load(dataset_run.latest_checkpoint())
    t = data.transitions()
    ens = Ensemble(t["obs"].shape[1], t["actions"].shape[1], [4], 2)
    ens.set_statistics(t["obs"], t["actions"], t["next_obs"])
    g = torch.Generator().manual_seed(0)
    obs_dim = t["obs"].shape[1]
    with torch.no_grad():
        ens.mean_d.zero_()
        for i, m in enumerate(ens.members):
            m.out.weight.zero_()
            m.out.bias.zero_()
            m.out.weight[:, obs_dim : obs_dim + t["actions"].shape[1]] = (
                (2 * i - 1) * 0.05 * torch.randn(obs_dim, t["actions"].shape[1], generator=g)
            )
    ens.save(tmp_path / "ens.pt", {"env": data.env})
    cfg = _config(str(dataset_run.latest_checkpoint()), str(tmp_path / "ens.pt"), penalty=1.0,
                  iterations=8, samples_per_iter=512, eval_every=100,
                  algo={"name": "npg", "max_kl": 0.3, "gamma": 0.5, "lam": 0.5})  # fmt: skip
    run = RunDir(tmp_path / "milo")
    run_milo_job(cfg, JobContext(run))
    cost = [r["cost_mean"] for r in run.read_metrics()]
    assert np.mean(cost[-2:]) < 0.92 * np.mean(cost[:2]) and cost[-1] < cost[0], cost
