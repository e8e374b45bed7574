"""The controllers shipped in policies/: each loads without pickle, matches its sidecar, and
runs a short deterministic evaluation (the 16-episode figures of policies/README.md are a
benchmark: `mimic eval policies/NAME.pt --episodes 16 --json`)."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from mimic.learn.evaluate import evaluate_policy
from mimic.learn.policy import load_policy

POLICIES = Path(__file__).parents[3] / "policies"
SHIPPED = {  # name -> (env id, motion)
    "walk": ("mimic/HumanoidImitate-v0", "walk"),
    "spinkick": ("mimic/HumanoidImitate-v0", "spinkick"),
    "amp_walk": ("mimic/HumanoidAMP-v0", "walk"),
}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_shipped_policy_is_small_and_matches_its_sidecar(name):
    path = POLICIES / f"{name}.pt"
    sidecar = json.loads((POLICIES / f"{name}.json").read_text())
    raw = path.read_bytes()
    assert len(raw) < 8 * 2**20  # network + normaliser only
    assert sidecar["sha256"] == hashlib.sha256(raw).hexdigest()
    assert sidecar["file_bytes"] == len(raw)
    doc = torch.load(path, weights_only=True)  # no pickle
    assert doc["format"] == "mimiclab-policy"
    assert not any(k.startswith(("value", "disc")) for k in doc["state_dict"])
    env_id, motion = SHIPPED[name]
    assert sidecar["env"]["id"] == env_id and sidecar["env"]["kwargs"]["motion"] == motion
    assert sidecar["evaluation"]["episodes"] == 16


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_shipped_policy_runs_a_short_evaluation(name):
    cfg, policy, _ = load_policy(POLICIES / f"{name}.pt")
    kwargs = cfg.env.kwargs.for_evaluation().model_copy(update={"horizon": 1.0})
    record = evaluate_policy(policy, cfg.env.id, kwargs, 1, 12345, scaling=cfg.env.action_scaling)
    assert 1 <= record["length"]["mean"] <= 30
    assert np.isfinite(record["dtw_cost"]["mean"]) and np.isfinite(record["pose_error"]["mean"])
