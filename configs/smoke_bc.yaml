# Runs in seconds: behaviour cloning of a linear balancing controller on InvertedPendulum-v5
# (a = clip(K·s) in [-1, 1], i.e. 3·K·s newtons; K balances the pole for 1000 steps).
env: {id: InvertedPendulum-v5}
algo:
  name: bc
  expert: {source: linear, gain: [[0.5, 5.0, 0.5, 0.5]], noise_std: 0.05, episodes: 2}
  epochs_per_iter: 2
  batch_size: 128
  lr: 3.0e-3
policy: {hidden: [32], value_hidden: [16], activation: tanh, init_std: 0.3, learn_std: true}
iterations: 3
checkpoint_every: 2
eval_episodes: 1
