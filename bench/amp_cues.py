"""Which cues let an AMP discriminator tell the DeepMimic walk policy from the walk clip?

Expert: the clip's AMP transitions exactly as the AMP learner draws them
(HumanoidAMPEnv.expert_transitions -> ExpertTransitions.sample, t ~ U[0, T]). Agent:
`info["amp_obs"]` of mimic/HumanoidImitate-v0 stepped by policies/walk.pt's mean actions, on
the env options and action scaling its evaluation uses. A 256-256 MLP is trained on a random
70 % of expert vs agent, features normalised by the expert's mean and std (floored as the
discriminator's normaliser floors it); held-out balanced accuracy on the other 30 % is
reported for: all features, pose blocks, velocity blocks, zero-variance expert features
dropped, expert transitions across the clip's cycle wrap (its last frame is not its first)
dropped, and the expert's velocity blocks recomputed as the central difference of the
interpolated pose path instead of sample_velocity. Controls: expert vs expert (should be
0.5) and sample_velocity expert vs central-difference expert. Then the 15 features with the
largest |agent mean − expert mean| / expert std.

    .venv/bin/python bench/amp_cues.py [--transitions N] [--seed S]
"""

import argparse
import json
import os
import time
from types import SimpleNamespace

import numpy as np
import torch
from torch import nn

from mimic.envs.amp import HumanoidAMPEnv
from mimic.envs.amp_features import (
    POSE_BLOCK,
    TRANSITION_SIZE,
    VEL_BLOCK,
    AmpLayout,
    amp_features_from_observations,
    amp_inputs_from_state,
    amp_transition_features,
)
from mimic.envs.character_state import state_from_clip
from mimic.learn.env_factory import ActionScaling, make_env
from mimic.learn.normaliser import RunningNormaliser
from mimic.learn.policy import load_policy
from mimic.motion.clip import _frame_velocities

POLICY = "policies/walk.pt"
EPISODE_STEPS = 600  # walk.pt's evaluation episodes run the full 20 s at 30 Hz
ZERO_STD = 1e-6
CD_H = 1e-3  # s, small against the clip's ~1/30 s frames (across a frame: the mean slope)
# the floor the AMP discriminator's input normaliser uses (Discriminator builds it with the default)
STD_FLOOR = float(RunningNormaliser(1).std_floor)
BLOCKS = ("pose_t", "pose_prev", "vel_t", "vel_prev")  # the transition's order


def feature_names(layout: AmpLayout) -> list[tuple[str, int, str]]:
    """(block, index in block, label) for each of the 226 numbers, from AmpLayout's slots."""
    joints = layout.skeleton.joints[1:]
    pose = ["root_height"] + [f"root_normal_{a}" for a in "xyz"]
    pose += [f"root_tangent_{a}" for a in "xyz"]
    pose += [""] * (POSE_BLOCK - len(pose))
    vel = [f"root_vel_{a}" for a in "xyz"] + [f"root_angvel_{a}" for a in "xyz"]
    vel += [""] * (VEL_BLOCK - len(vel))
    for q, k in enumerate(layout.spherical):
        for i, a in enumerate("xyz"):
            pose[layout.pose_sph_normal[q, i]] = f"{joints[k].name}_normal_{a}"
            pose[layout.pose_sph_tangent[q, i]] = f"{joints[k].name}_tangent_{a}"
            vel[layout.vel_sph[q, i]] = f"{joints[k].name}_angvel_{a}"
        vel[layout.vel_sph[q, 2] + 1] = f"{joints[k].name}_pad"
    for q, k in enumerate(layout.revolute):
        pose[layout.pose_rev[q]] = f"{joints[k].name}_angle"
        vel[layout.vel_rev[q]] = f"{joints[k].name}_rate"
    for e, b in enumerate(layout.end_effectors):
        for i, a in enumerate("xyz"):
            pose[layout.pose_ee[3 * e + i]] = f"{layout.skeleton.joints[b].name}_ee_{a}"
    out = []
    for block in BLOCKS:
        labels = pose if block.startswith("pose") else vel
        out += [(block, i, labels[i]) for i in range(len(labels))]
    assert len(out) == TRANSITION_SIZE
    return out


@torch.no_grad()
def agent_transitions(n: int, seed: int):
    """(n, 226) amp_obs of the deterministic walk policy, the seeds used, and the largest
    |amp_obs − φ(o_t, o_{t−1})| (the env's kernel layout against amp_features.py's)."""
    cfg, policy, _ = load_policy(POLICY)
    env = make_env(cfg.env.id, cfg.env.kwargs.for_evaluation())
    scale = ActionScaling.for_space(env.action_space, cfg.env.action_scaling)
    skeleton = env.unwrapped.motion.skeleton
    rows, seeds, layout_err, falls = [], [], 0.0, 0
    while sum(len(r) for r in rows) < n:
        s = seed + len(seeds)
        seeds.append(s)
        obs, _ = env.reset(seed=s)
        ep, done = [], False
        while not done and len(ep) < EPISODE_STEPS:
            a = policy.mean_action(torch.as_tensor(obs, dtype=torch.float32)[None])[0]
            prev = obs
            obs, _, term, trunc, info = env.step(scale.to_env(a.numpy().astype(np.float64)))
            ep.append(info["amp_obs"])
            phi = amp_features_from_observations(obs, prev, skeleton, phase=True)
            layout_err = max(layout_err, float(np.abs(phi - info["amp_obs"]).max()))
            done = term or trunc
        falls += bool(info.get("fallen", False))
        rows.append(np.stack(ep))
    local_root = env.unwrapped.local_root_amp
    env.close()
    return np.concatenate(rows)[:n], seeds, layout_err, falls, cfg.env, local_root


def central_difference_features(expert, times: np.ndarray) -> np.ndarray:
    """Expert transitions at `times` (the features' own path: state_from_clip ->
    amp_inputs_from_state -> amp_transition_features), the velocity input being the
    central difference of sample_pose at t ± h, in the clip's own finite-difference
    convention (_frame_velocities over the frame pairs (t − h, t + h)), taken at cycle-local
    times: a difference, so the per-cycle root offset drops out."""
    m, dt = expert.motion, expert.control_dt
    both = np.concatenate([times, times - dt])
    # the walk clip's last frame is not its first, so the path jumps at each cycle wrap: the
    # stencil stays inside the cycle (one-sided within h of its ends)
    local = np.mod(both, m.duration) if m.is_cyclic else np.clip(both, 0.0, m.duration)
    lo, hi = np.maximum(local - CD_H, 0.0), np.minimum(local + CD_H, m.duration - 1e-9)
    pairs = np.stack([m.sample_pose(lo), m.sample_pose(hi)], axis=1)
    gaps = np.stack([hi - lo, np.ones_like(lo)], axis=1).ravel()[:-1]  # pair, junk, pair, …
    fake = SimpleNamespace(
        poses=pairs.reshape(-1, pairs.shape[-1]),
        skeleton=m.skeleton,
        frame_times=np.concatenate([[0.0], np.cumsum(gaps)]),
    )
    vel = _frame_velocities(fake)[0::2]  # rows lo → hi; the odd rows span two times
    layout = AmpLayout(m.skeleton)
    x = amp_inputs_from_state(state_from_clip(m.skeleton, m.sample_pose(both), vel), layout)
    k = len(times)
    return amp_transition_features(
        x.take(slice(0, k)), x.take(slice(k, None)), layout, expert.local_root
    ).astype(np.float32)


def held_out_accuracy(expert: np.ndarray, agent: np.ndarray, seed: int, steps: int = 400) -> float:
    """Balanced accuracy on a random 30 % of a 256-256 MLP fitted to the other 70 %."""
    mean, std = expert.mean(0), np.maximum(expert.std(0), STD_FLOOR)
    x = np.concatenate([expert, agent]).astype(np.float64)
    x = torch.as_tensor((x - mean) / std, dtype=torch.float32)
    y = torch.cat([torch.ones(len(expert)), torch.zeros(len(agent))])
    g = torch.Generator().manual_seed(seed)
    perm = torch.randperm(len(x), generator=g)
    cut = int(0.7 * len(x))
    tr, te = perm[:cut], perm[cut:]
    torch.manual_seed(seed)
    dims = [x.shape[1], 256, 256]
    layers = [
        m for a, b in zip(dims[:-1], dims[1:], strict=True) for m in (nn.Linear(a, b), nn.ReLU())
    ]
    net = nn.Sequential(*layers, nn.Linear(dims[-1], 1))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    loss_fn = nn.BCEWithLogitsLoss()
    for _ in range(steps):
        b = tr[torch.randint(0, len(tr), (512,), generator=g)]
        opt.zero_grad()
        loss_fn(net(x[b]).squeeze(-1), y[b]).backward()
        opt.step()
    with torch.no_grad():
        pred = net(x[te]).squeeze(-1) > 0
    yt = y[te].bool()
    return round(0.5 * float(pred[yt].float().mean() + (~pred[~yt]).float().mean()), 4)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--transitions", type=int, default=3000, help="agent (= expert) samples")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)  # a shared 2-core machine
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    t0 = time.perf_counter()
    n, seed = args.transitions, args.seed

    expert_src = HumanoidAMPEnv.expert_transitions("walk", 30.0)  # what learners.py builds
    agent, seeds, layout_err, falls, env_cfg, local_root = agent_transitions(n, 1000 + seed)
    t_roll = time.perf_counter() - t0
    rng = np.random.default_rng([seed, 0xA3])
    expert = expert_src.sample(n, rng)  # the learner's own draw: ExpertTransitions.sample
    expert2 = expert_src.sample(n, rng)  # a second draw for the expert-vs-expert control
    # the same draw's times again (sample uses rng.uniform(0, T, n) only), for the CD variant
    times = np.random.default_rng([seed, 0xA3]).uniform(0.0, expert_src.motion.duration, n)
    expert_cd = central_difference_features(expert_src, times)
    # CD pose blocks must be the learner's own (same times); pose_same is their gap
    pose_same = float(np.abs(expert_cd[:, : 2 * POSE_BLOCK] - expert[:, : 2 * POSE_BLOCK]).max())
    # how far sample_velocity is from the pose path's derivative, in expert σ (floored)
    vel_gap = np.abs(expert_cd - expert)[:, 2 * POSE_BLOCK :]
    vel_gap_z = float((vel_gap / np.maximum(expert.std(0), STD_FLOOR)[2 * POSE_BLOCK :]).max())
    assert agent.shape[1] == expert.shape[1] == expert_src.size == TRANSITION_SIZE
    assert local_root == expert_src.local_root, "the env's and the learner's root frames differ"
    kw = env_cfg.kwargs.for_evaluation()
    print(
        f"env {env_cfg.id} motion {kw.motion}, action scaling {env_cfg.action_scaling}, "
        f"contact_solref {kw.contact_solref}"
    )
    print(
        f"agent seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} episodes, {falls} fell), "
        f"{len(agent)} transitions; expert {len(expert)} (rng [{seed}, 0xA3]), width "
        f"{agent.shape[1]} both, local_root {expert_src.local_root} both"
    )
    print(
        f"layout check: max |amp_obs − φ(o_t, o_t−1)| = {layout_err:.2e}; CD expert pose "
        f"blocks vs learner's: {pose_same:.1e}, its velocities up to {vel_gap_z:.1f} σ from "
        f"sample_velocity's; rollout {t_roll:.0f} s"
    )

    pose = np.arange(2 * POSE_BLOCK)
    vel = np.arange(2 * POSE_BLOCK, TRANSITION_SIZE)
    live = np.flatnonzero(expert.std(0) >= ZERO_STD)
    # expert transitions whose t − dt lies in the previous cycle: they carry the wrap's jump
    wrap = np.mod(times, expert_src.motion.duration) < expert_src.control_dt
    variants = {
        "all": (expert, agent),
        "pose_only": (expert[:, pose], agent[:, pose]),
        "vel_only": (expert[:, vel], agent[:, vel]),
        "no_zero_var": (expert[:, live], agent[:, live]),
        "no_wrap_transitions": (expert[~wrap], agent),
        "cd_vel_all": (expert_cd, agent),
        "cd_vel_only": (expert_cd[:, vel], agent[:, vel]),
        "cd_vel_no_zero_var": (expert_cd[:, live], agent[:, live]),
        "control_expert_vs_expert": (expert, expert2),
        "control_sampled_vs_cd_vel": (expert[:, vel], expert_cd[:, vel]),
    }
    acc = {k: held_out_accuracy(e, a, seed) for k, (e, a) in variants.items()}
    print(
        f"\nheld-out balanced accuracy (256-256 MLP, 400 Adam steps, 70/30, std floor "
        f"{STD_FLOOR}; no_zero_var drops {TRANSITION_SIZE - len(live)} features, "
        f"no_wrap {wrap.sum()} expert transitions across the cycle wrap)"
    )
    for k, v in acc.items():
        print(f"  {k:28s} {v:.4f}")

    names = feature_names(AmpLayout(expert_src.motion.skeleton))
    std = np.maximum(expert.std(0), STD_FLOOR)
    z = np.abs(agent.mean(0) - expert.mean(0)) / std
    z_cd = np.abs(agent.mean(0) - expert_cd.mean(0)) / np.maximum(expert_cd.std(0), STD_FLOOR)
    top = np.argsort(-z)[:15]
    print("\ntop 15 cues |agent mean − expert mean| / max(expert std, floor)")
    print(
        f"  {'#':>3} {'block':9} {'idx':>3} {'feature':24} {'z':>8} {'z(cd)':>7} "
        f"{'expert mean':>11} {'expert std':>10} {'agent mean':>10} {'agent std':>9}"
    )
    cues = []
    for j in top:
        block, i, label = names[j]
        row = dict(col=int(j), block=block, index=i, feature=label)
        row.update(z=round(float(z[j]), 2), z_cd=round(float(z_cd[j]), 2))
        for who, x in (("expert", expert), ("agent", agent)):
            row[f"{who}_mean"], row[f"{who}_std"] = float(x[:, j].mean()), float(x[:, j].std())
        cues.append(row)
        print(
            f"  {j:3d} {block:9} {i:3d} {label:24} {row['z']:8.2f} {row['z_cd']:7.2f} "
            f"{row['expert_mean']:11.4f} {row['expert_std']:10.4f} {row['agent_mean']:10.4f} "
            f"{row['agent_std']:9.4f}"
        )
    zero = [names[j][2] + f"@{names[j][0]}" for j in np.flatnonzero(expert.std(0) < ZERO_STD)]
    wall = time.perf_counter() - t0
    print(f"\nwall {wall:.0f} s")
    record = dict(load_average=os.getloadavg(), seed=seed, agent_seeds=seeds, falls=falls)
    record.update(agent_transitions=len(agent), expert_transitions=len(expert))
    record.update(layout_max_abs_err=layout_err, cd_vs_sampled_vel_max_z=round(vel_gap_z, 2))
    record.update(std_floor=STD_FLOOR, cd_h=CD_H, wrap_transitions=int(wrap.sum()))
    record.update(zero_var_features=zero, accuracy=acc)
    print(json.dumps(dict(record, top_cues=cues, wall_s=round(wall, 1))))


if __name__ == "__main__":
    main()
