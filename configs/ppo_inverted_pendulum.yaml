# Sanity check: PPO on Gymnasium's InvertedPendulum-v5 (return 1000 = balanced for 1000 steps).
# Small tanh networks and a learned std, as usual for Gymnasium's MuJoCo tasks.
env: {id: InvertedPendulum-v5}
algo:
  name: ppo
  gamma: 0.99
  lam: 0.95
  epochs: 5
  minibatch_size: 64
  actor_lr: 3.0e-4
  critic_lr: 1.0e-3
  actor_weight_decay: 0.0
policy:
  hidden: [64, 64]
  value_hidden: [64, 64]
  activation: tanh
  init_std: 0.5
  learn_std: true
rollout: {samples_per_iter: 1024, num_envs: 4}
iterations: 40
checkpoint_every: 10
eval_episodes: 5
seed: 0
