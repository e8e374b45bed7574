import numpy as np
import pytest
import torch

from mimic.errors import ConfigError
from mimic.jobs.runner import run_job
from mimic.learn.bc import BehaviourCloning
from mimic.learn.config import ExpertConfig, TrainConfig
from mimic.learn.expert import load_expert_data
from mimic.learn.learners import demonstrations
from mimic.learn.networks import GaussianPolicy
from mimic.learn.train import train
from mimic.runs.context import EXIT_BAD_CONFIG
from mimic.runs.rundir import RunDir


def test_bc_recovers_a_linear_gaussian_expert(tmp_path):
    rng = np.random.default_rng(0)
    w = np.array([[0.5, -0.3, 0.2], [0.1, 0.4, -0.6]])
    b = np.array([0.1, -0.2])
    sigma = np.array([0.1, 0.3])
    obs = rng.normal(size=(4000, 3)).astype(np.float32)
    actions = (obs @ w.T + b + sigma * rng.normal(size=(4000, 2))).astype(np.float32)
    np.savez(tmp_path / "expert.npz", obs=obs, actions=actions)
    cfg = TrainConfig.model_validate(
        {
            "env": {"id": "InvertedPendulum-v5"},  # not stepped: only the dataset is used
            "algo": {
                "name": "bc",
                "expert": {"source": "dataset", "path": str(tmp_path / "expert.npz")},
                "epochs_per_iter": 1,
                "lr": 3e-3,
                "batch_size": 200,
            },
        }
    )
    torch.manual_seed(0)
    policy = GaussianPolicy(3, 2, [32], "tanh", init_std=1.0, learn_std=True)
    bc = BehaviourCloning(policy, cfg.algo, demonstrations(cfg))
    g = torch.Generator().manual_seed(0)
    for _ in range(60):
        stats = bc.update(None, g)
    test = rng.normal(size=(500, 3)).astype(np.float32)
    with torch.no_grad():
        mean = policy.mean_action(torch.as_tensor(test)).numpy()
    error = np.abs(mean - (test @ w.T + b))
    assert error.mean() < 0.03  # a tanh MLP: close to linear over the data, not exactly
    assert np.abs(mean.mean(0) - b).max() < 0.05
    np.testing.assert_allclose(policy.log_std.exp().detach().numpy(), sigma, rtol=0.1)
    # NLL at the optimum: Σ_j (½ log 2π + log σ_j + ½)
    optimum = float(np.sum(0.5 * np.log(2 * np.pi) + np.log(sigma) + 0.5))
    assert abs(stats["bc_nll"] - optimum) < 0.05


def test_expert_from_a_checkpoint_and_bad_datasets(tmp_path, config_doc):
    train(TrainConfig.model_validate(config_doc("smoke_ppo.yaml")), RunDir(tmp_path / "ppo"))
    cfg = ExpertConfig(source="checkpoint", path=str(tmp_path / "ppo"), episodes=2)
    data = load_expert_data(cfg, "InvertedPendulum-v5", {}, "box", seed=0)
    assert data["obs"].shape[1] == 4 and data["actions"].shape[1] == 1
    assert len(data["obs"]) == len(data["next_obs"]) == len(data["actions"])
    with pytest.raises(ValueError, match="trained on 'InvertedPendulum-v5'"):
        load_expert_data(cfg, "Hopper-v5", {}, "box", seed=0)
    np.savez(tmp_path / "no_actions.npz", obs=np.zeros((3, 4)))
    bad = ExpertConfig(source="dataset", path=str(tmp_path / "no_actions.npz"))
    with pytest.raises(ValueError, match="missing array 'actions'"):
        load_expert_data(bad, "InvertedPendulum-v5", {}, "box", seed=0)
    np.savez(tmp_path / "short.npz", obs=np.zeros((3, 4)), actions=np.zeros((2, 1)))
    bad = ExpertConfig(source="dataset", path=str(tmp_path / "short.npz"))
    with pytest.raises(ValueError, match="'actions' has 2 rows, 'obs' has 3"):
        load_expert_data(bad, "InvertedPendulum-v5", {}, "box", seed=0)


def test_demonstrations_that_do_not_fit_the_env_are_a_config_error(tmp_path):
    np.savez(tmp_path / "wide.npz", obs=np.zeros((8, 7), np.float32), actions=np.zeros((8, 1)))
    doc = {
        "env": {"id": "InvertedPendulum-v5"},
        "algo": {"name": "bc", "expert": {"source": "dataset", "path": str(tmp_path / "wide.npz")}},
        "iterations": 1,
    }
    run = RunDir(tmp_path / "run")
    run.write_job("train", TrainConfig.model_validate(doc).model_dump(mode="json"))
    assert run_job(run.path) == EXIT_BAD_CONFIG  # the run loads the data, sees 7 features, not 4
    assert run.read_result() is None
    with pytest.raises(ConfigError, match="expert observations have 7 features, the env 4") as e:
        train(TrainConfig.model_validate(doc), RunDir(tmp_path / "direct"))
    assert e.value.field == "algo.expert"
