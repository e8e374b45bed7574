# Offline imitation, the thesis' spinkick study at the walk study's sizes: the
# thesis' motion and its 10 s horizon, everything else as configs/offline_walk_study.yaml so it
# runs on 2 cores in well under an hour (configs/offline_spinkick_study.yaml has the thesis'
# sizes: 1 M transitions, 4 × 512 units for 500 epochs, 300 MILO iterations of 20 k samples).
# Behaviour policies: the checkpoints of a short DeepMimic spinkick run and the shipped
# spinkick controller (the thesis used AMP spinkick checkpoints), made first with
#   mimic train configs/deepmimic_spinkick.yaml --out out/offline/behaviour_spinkick \
#     --set max_wall_time_s=900 --set checkpoint_every=12 --set eval_every=0 --set eval_episodes=0
# then: mimic milo study configs/offline_spinkick_small.yaml --out out/offline/spinkick_small
stages:
  - name: d1
    kind: dataset
    config: &dataset
      behaviour: [out/offline/behaviour_spinkick, policies/spinkick.pt]
      transitions: 8000
      eval_episodes: 4
      horizon: 10.0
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
      expert: {trajectories: 200, horizon: 10.0}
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
