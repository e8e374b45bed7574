# Sanity check: PPO on Gymnasium's Hopper-v5, 1 M samples (the usual PPO benchmark budget).
env: {id: Hopper-v5}
algo:
  name: ppo
  gamma: 0.99
  lam: 0.95
  epochs: 10
  minibatch_size: 64
  actor_lr: 3.0e-4
  critic_lr: 1.0e-3
  actor_weight_decay: 0.0
  advantage_clip: null
  bound_loss_weight: 0.0
  max_grad_norm: 0.5
policy:
  hidden: [64, 64]
  value_hidden: [64, 64]
  activation: tanh
  init_std: 1.0
  learn_std: true
  init_output_scale: 0.01
rollout: {samples_per_iter: 2048, num_envs: 1}
iterations: 489
checkpoint_every: 50
eval_every: 50
eval_episodes: 5
seed: 0
