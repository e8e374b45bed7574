# Offline imitation, the thesis' spinkick study (§6.4-§6.5): 10 s horizon, 1 M transitions,
# D1 (all checkpoints), D2 (a middle band), D3 (near expert), the ensemble of Table 6.2
# (4 × DenseNet 4 × 512, Adam 1e-4 / eps 1e-4, batch 128, 500 epochs), 200 expert playbacks,
# MILO with NPG and the RFF discriminator (as the thesis) and with the neural one (its fix).
# Behaviour policies: checkpoints of an AMP spinkick run (the thesis used AMP checkpoints):
#   mimic train configs/amp_spinkick.yaml --out out/offline/behaviour_spinkick
# then: mimic milo study configs/offline_spinkick_study.yaml --out out/offline/spinkick_study
# The thesis chose D2 from the checkpoints between iterations 4200 and 5200 by looking at
# Fig. 6.3; here the bands are quantiles of the measured mean DTW costs (set `iterations` or
# `cost_band` instead once the per-checkpoint table of d1 is known).
stages:
  - name: d1
    kind: dataset
    config: &dataset
      behaviour: out/offline/behaviour_spinkick
      transitions: 1000000
      eval_episodes: 16
      horizon: 10.0
      seed: 0
  - name: d2
    kind: dataset
    config: {<<: *dataset, cost_quantiles: [0.3, 0.7], seed: 1}
  - name: d3
    kind: dataset
    config: {<<: *dataset, cost_quantiles: [0.0, 0.1], seed: 2}
  - name: dynamics
    kind: dynamics
    config: {dataset: "@d2", epochs: 500, replay_trajectories: 32, replay_steps: 300}
  - name: bc_d1
    kind: bc
    config: &bc {dataset: "@d1", epochs: 200, eval_every: 10, eval_episodes: 8}
  - name: bc_d2
    kind: bc
    config: {<<: *bc, dataset: "@d2"}
  - name: bc_d3
    kind: bc
    config: {<<: *bc, dataset: "@d3"}
  - name: milo_rff
    kind: milo
    config: &milo
      dataset: "@d2"
      dynamics: "@dynamics"
      expert: {trajectories: 200, horizon: 10.0}
      discriminator: {kind: rff, features: 4096}
      samples_per_iter: 20000
      num_envs: 16
      iterations: 300
      eval_every: 10
      eval_episodes: 8
  - name: milo_neural
    kind: milo
    config: {<<: *milo, discriminator: {kind: neural, hidden: [512, 512], steps_per_iter: 50}}
