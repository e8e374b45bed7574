"""MILO runs inside SimEnv: it logs the model and real-env metrics, resumes, and lowers the
cost it is given: the bonus (λ = 1) and the discriminator's IPM cost (λ = 0)."""

import numpy as np
import torch

from mimic.envs.observation import NUM_BODIES
from mimic.jobs.offline import run_milo_job
from mimic.offline.config import MiloConfig
from mimic.offline.dataset import OfflineDataset
from mimic.offline.discriminators import TransitionFeatures
from mimic.offline.dynamics import Ensemble
from mimic.offline.expert_set import expert_transitions
from mimic.runs.context import JobContext
from mimic.runs.rundir import RunDir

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


def velocity_setting_ensemble(data: OfflineDataset, centre: np.ndarray, seed: int,
                              gain: float = 2.0, k: int = 4, amp: float = 0.8):  # fmt: skip
    """Two identical members (bonus 0) whose s' keeps the pose of s and whose body velocities
    are set by the first k action numbers alone, in the features' units (s − μ)/σ:

        norm(s')_v = norm(centre)_v + G·(a − a*)_{:k},   G = gain·N(0, 1/k),  a*_{:k} ~ U[−amp, amp]

    With `centre` the expert's mean next state, a = a* gives every transition the expert's
    mean velocities: the expert's (s, s') are as near as this model gets, by the action alone,
    one step at a time (no accumulation, no falls)."""
    t = data.transitions()
    obs_dim, act_dim = t["obs"].shape[1], t["actions"].shape[1]
    feats = TransitionFeatures(t["obs"])
    mu, sd = torch.as_tensor(feats.mean), torch.as_tensor(feats.std)
    g = torch.Generator().manual_seed(seed)
    a_star = torch.zeros(act_dim)
    a_star[:k] = amp * (2 * torch.rand(k, generator=g) - 1)
    vel = torch.arange(obs_dim - 6 * NUM_BODIES, obs_dim)  # the bodies' vel, angvel: last
    ens = Ensemble(obs_dim, act_dim, [4], 2)
    ens.set_statistics(t["obs"], t["actions"], t["next_obs"])
    with torch.no_grad():
        ens.mean_s.copy_(mu)  # the model's state input is norm(s)
        ens.std_s.copy_(sd)
        ens.mean_d.zero_()  # Δs = σ·ŷ
        ens.std_d.copy_(sd)
        ens.mean_a.copy_(a_star)  # its action input is a − a*
        ens.std_a.fill_(1.0)
        G = gain * torch.randn(len(vel), k, generator=g) / k**0.5
        for m in ens.members:
            m.out.weight.zero_()
            m.out.bias.zero_()
            m.out.weight[vel, vel] = -1.0  # ŷ_v = −norm(s)_v + norm(centre)_v + G(a − a*)
            m.out.bias[vel] = (torch.as_tensor(centre) - mu)[vel] / sd[vel]
            m.out.weight[vel, obs_dim : obs_dim + k] = G
    return ens


def test_a_tiny_run_lowers_its_ipm_cost(dataset_run, tmp_path):
    """λ = 0: the discriminator's cost alone. Where the actions set s' and the expert's mean
    velocities are reachable, MILO's NPG steps on −f_k (the RFF witness refitted every
    iteration) move the policy towards the expert: MMD² between its transitions and the
    expert's (E_π f_k − E_e f_k, the IPM of the witness) falls to well under half in 8
    iterations, and the IPM return Σ −f_k rises. (Measured when this was written: 0.31 → 0.06;
    with the reward's sign flipped it rose to 0.66, with a zero cost (λ = 1, no bonus) it
    stayed near 0.25.)"""
    data = OfflineDataset.load(dataset_run.latest_checkpoint())
    cfg = _config(str(dataset_run.latest_checkpoint()), str(tmp_path / "ens.pt"), penalty=0.0,
                  iterations=8, samples_per_iter=1024, eval_every=100,
                  policy={**SMALL, "hidden": [8]},
                  algo={"name": "npg", "max_kl": 0.5, "gamma": 0.5, "lam": 0.9})  # fmt: skip
    expert = expert_transitions(data.env, cfg.expert.trajectories, 1.0, cfg.seed + 17)  # Milo's
    ens = velocity_setting_ensemble(data, expert["next_obs"].mean(0), seed=0)
    ens.save(tmp_path / "ens.pt", {"env": data.env})
    run = RunDir(tmp_path / "milo")
    run_milo_job(cfg, JobContext(run))
    rows = run.read_metrics()
    mmd2, ipm_return = ([r[k] for r in rows] for k in ("mmd2", "ipm_return"))
    kw = data.env["kwargs"]
    full = round(kw["horizon"] * kw["control_hz"])  # no model episode ends early
    assert all(r["bonus_mean"] == 0 and r["model_episode_length"] == full for r in rows)
    assert np.mean(mmd2[-2:]) < 0.4 * np.mean(mmd2[:2]) and mmd2[-1] < mmd2[0], mmd2
    assert np.mean(ipm_return[-2:]) > np.mean(ipm_return[:2]), ipm_return
