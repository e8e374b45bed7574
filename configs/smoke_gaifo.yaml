# Runs in seconds: GAIfO (state-only: (s, s') pairs) on InvertedPendulum-v5 against the linear balancing controller.
env: {id: InvertedPendulum-v5}
algo:
  name: gaifo
  expert: {source: linear, gain: [[0.5, 5.0, 0.5, 0.5]], noise_std: 0.05, episodes: 2}
  epochs: 2
  minibatch_size: 64
  actor_lr: 3.0e-4
  actor_weight_decay: 0.0
  disc: {hidden: [32], batch_size: 64}
policy: {hidden: [16], value_hidden: [16], activation: tanh, init_std: 0.5, learn_std: true}
rollout: {samples_per_iter: 256, num_envs: 2}
iterations: 3
checkpoint_every: 2
eval_episodes: 1
