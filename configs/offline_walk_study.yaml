# Offline imitation, small walk study: BC on D1/D2/D3-like datasets against MILO
# with the RFF and the neural discriminator, all on 2 cores in about 30 minutes (quiet machine).
# Behaviour policies, from poor to the best there is: the checkpoints of a short DeepMimic walk
# run and of a run that continues the shipped walk controller, made first with
#   mimic train configs/deepmimic_walk.yaml --out out/offline/behaviour_walk \
#     --set max_wall_time_s=900 --set checkpoint_every=12 --set eval_every=0 --set eval_episodes=0
#   mimic train configs/deepmimic_walk.yaml --out out/offline/behaviour_walk_warm \
#     --set warm_start.policy=policies/walk.pt --set max_wall_time_s=2400 \
#     --set checkpoint_every=50 --set eval_every=0 --set eval_episodes=0
# then: mimic milo study configs/offline_walk_study.yaml --out out/offline/walk_study
# Smaller than the thesis (docs/offline/README.md) to fit the budget: 5 s horizon (thesis
# 10 s), 8 k transitions (1 M), an ensemble of 4 × 256 units trained 40 epochs (4 × 512,
# 500 epochs), 30 MILO iterations; bands are quantiles of the measured checkpoints' mean DTW cost.
stages:
  - name: d1
    kind: dataset
    config: &dataset
      behaviour: [out/offline/behaviour_walk, out/offline/behaviour_walk_warm]
      transitions: 8000
      eval_episodes: 4
      horizon: 5.0
      seed: 0
  - name: d2
    kind: dataset
    config: {<<: *dataset, cost_quantiles: [0.25, 0.75], seed: 1}
  - name: d3
    kind: dataset
    config: {<<: *dataset, cost_quantiles: [0.0, 0.15], seed: 2}
  - name: dynamics
    kind: dynamics
    config:
      dataset: "@d2"
      ensemble_size: 4
      hidden: [256, 256, 256, 256]
      lr: 1.0e-4
      adam_eps: 1.0e-4
      batch_size: 128
      epochs: 40
      checkpoint_every: 10
      replay_trajectories: 16
      replay_steps: 60
  - name: bc_d1
    kind: bc
    config: &bc {dataset: "@d1", epochs: 30, eval_every: 5, eval_episodes: 4}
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
      expert: {trajectories: 200}
      discriminator: {kind: rff, features: 2048}
      penalty: 0.1
      samples_per_iter: 2048
      num_envs: 8
      iterations: 30
      bc_warmstart_epochs: 5
      eval_every: 5
      eval_episodes: 4
      checkpoint_every: 10
  - name: milo_neural
    kind: milo
    config: {<<: *milo, discriminator: {kind: neural, hidden: [256, 256], steps_per_iter: 20}}
