"""The dynamics ensemble: DenseNet layers, a fit of a known linear system, the bonus, the
replay error."""

import numpy as np
import torch

from mimic.offline.dynamics import (
    DenseMLP,
    Ensemble,
    EnsembleTrainer,
    disagreement,
    fit_ensemble,
    replay_error,
)


def test_every_layer_sees_the_input_and_all_earlier_layers():
    net = DenseMLP(5, 3, [8, 4, 2])
    assert [layer.in_features for layer in net.layers] == [5, 13, 17]
    assert net.out.in_features == 19


def _linear_system(n: int, seed: int):
    g = np.random.default_rng(seed)
    a = np.eye(4) + 0.1 * g.standard_normal((4, 4))
    b = 0.5 * g.standard_normal((4, 2))
    obs, act = g.standard_normal((n, 4)), g.standard_normal((n, 2))
    return a, b, {"obs": obs, "actions": act, "next_obs": obs @ a.T + act @ b.T}


def test_ensemble_learns_a_linear_system_and_replays_it():
    a, b, train = _linear_system(2000, 0)
    _, _, val = _linear_system(300, 1)
    val = {"obs": val["obs"], "actions": val["actions"],
           "next_obs": val["obs"] @ a.T + val["actions"] @ b.T}  # fmt: skip
    torch.manual_seed(0)
    ens = Ensemble(4, 2, [32, 32], 2)
    ens.set_statistics(train["obs"], train["actions"], train["next_obs"])
    rows = []
    fit_ensemble(ens, EnsembleTrainer(ens, 3e-3, 1e-4, 64, 0), train, val, range(25),
                 lambda e, r: rows.append(r) or False)  # fmt: skip
    assert rows[-1]["val_loss"] < 0.02 * rows[0]["val_loss"] and rows[-1]["val_loss"] < 0.01
    assert {"train_loss/0", "val_loss/1"} <= rows[-1].keys()
    s = torch.as_tensor(val["obs"][:50], dtype=torch.float32)
    u = torch.as_tensor(val["actions"][:50], dtype=torch.float32)
    truth = val["next_obs"][:50]
    for m in range(2):
        pred = ens.next_state(s, u, m).detach().numpy()
        assert np.abs(pred - truth).max() < 0.2
    # replay: a trajectory of the system, rolled open loop through both models
    g = np.random.default_rng(2)
    acts = g.standard_normal((8, 2)) * 0.3
    states = [g.standard_normal(4) * 0.3]
    for u_t in acts:
        states.append(a @ states[-1] + b @ u_t)
    err = replay_error(ens, [(np.array(states), acts)], steps=8)
    assert len(err["absolute"]) == 8 and err["relative"][0] < 0.1 and err["absolute"][-1] < 0.5


def test_bonus_is_the_largest_pairwise_distance_of_the_members():
    torch.manual_seed(0)
    ens = Ensemble(3, 1, [8], 3)
    s, a = torch.randn(5, 3), torch.randn(5, 1)
    y = ens.predict_normalised(s, a)
    expected = (
        torch.stack([(y[i] - y[j]).norm(dim=-1) for i in range(3) for j in range(3)]).max(0).values
    )
    torch.testing.assert_close(disagreement(ens, s, a), expected)
    ens.members[1].load_state_dict(ens.members[0].state_dict())
    ens.members[2].load_state_dict(ens.members[0].state_dict())
    assert disagreement(ens, s, a).abs().max() == 0  # agreeing members: no penalty


def test_dynamics_stage_writes_curves_replay_error_and_a_loadable_ensemble(ensemble_run):
    import json

    rows = ensemble_run.read_metrics()
    assert [r["step"] for r in rows] == list(range(15))
    assert rows[-1]["train_loss"] < rows[0]["train_loss"]
    replay = json.loads((ensemble_run.evals / "replay.json").read_text())
    assert replay["trajectories"] >= 1 and len(replay["absolute"]) >= 1
    ens, state = Ensemble.load(ensemble_run.latest_checkpoint())
    assert len(ens) == 3 and state["env"]["id"] == "mimic/HumanoidImitate-v0"
