# Walk recipe study, arm "modern" (README "Learning results"): deepmimic_walk.yaml changed the
# way MimicKit/Isaac-style trainers run PPO: 4 epochs of minibatch 512, the actor step size
# adapted to a KL target, value targets normalised, γ 0.99 with 10 s training episodes and
# early termination on pose error (frame cost > 0.25 m). Evaluation uses the env's defaults.
env:
  id: mimic/HumanoidImitate-v0
  kwargs: {motion: walk, horizon: 10.0, pose_termination: 0.25}
  action_scaling: none
algo:
  name: ppo
  gamma: 0.99
  lam: 0.95
  clip_ratio: 0.2
  epochs: 4
  minibatch_size: 512
  actor_lr: 5.0e-5
  kl_target: 0.02
  critic_lr: 1.0e-3
  normalize_value_targets: true
  actor_weight_decay: 5.0e-4
  advantage_clip: 4.0
  bound_loss_weight: 10.0
  reward_range: [0.0, 1.0]
policy:
  hidden: [1024, 512]
  value_hidden: [1024, 512]
  activation: relu
  init_std: 0.05
  learn_std: false
  init_output_scale: 0.01
rollout:
  samples_per_iter: 4096
  num_envs: 8
  num_workers: 0
  finish_episodes: true
  exploration: {rate_begin: 1.0, rate_end: 0.2, anneal_samples: 64.0e+6}
iterations: 100000
checkpoint_every: 25
keep_checkpoints: 3
eval_every: 50
eval_episodes: 4
seed: 0
