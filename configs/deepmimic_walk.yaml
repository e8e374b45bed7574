# DeepMimic: PPO on the imitate env, walk clip (docs/deepmimic-reference.md §10).
# Deviations: Adam step sizes (original: momentum SGD 2e-6 / 5e-4 on 16 MPI workers); a
# fixed 20 s horizon (the original anneals it from 0.5 s to 20 s over 32 M samples, a budget
# far beyond what these runs spend); a budget of 20 M samples instead of a wall-clock limit.
# Expected on two quiet cores: 20 M samples at 1,800-2,300 samples/s end to end, about 2.5-3 h
# with evaluations. policies/walk.pt met the walk goal at 18.5 M samples, over two runs of
# earlier versions of this recipe (policies/README.md); this file as it stands has not yet been
# carried from scratch to the goal.
env:
  id: mimic/HumanoidImitate-v0
  kwargs: {motion: walk, horizon: 20.0}
  action_scaling: none
algo:
  name: ppo
  gamma: 0.95
  lam: 0.95
  clip_ratio: 0.2
  epochs: 1
  minibatch_size: 256
  actor_lr: 2.0e-5
  critic_lr: 1.0e-3
  actor_weight_decay: 5.0e-4
  advantage_clip: 4.0
  bound_loss_weight: 10.0
  reward_range: [0.0, 1.0]
policy:
  hidden: [1024, 512]
  value_hidden: [1024, 512]
  activation: relu
  # DeepMimic's fixed std 0.05 and output-layer init 0.01, in its normalised action units
  # (σ = π per exp-map component, 2·range per hinge): 0.025 / 0.05 per dimension of the box
  std_units: deepmimic
  init_std: 0.05
  learn_std: false
  init_output_scale: 0.01
rollout:
  samples_per_iter: 4096
  num_envs: 8
  # two processes, each stepping its 4 slots as the rows of one batched env on one MuJoCo
  # thread: 1.5x the samples/s of one process with 2 threads on two cores (bench/
  # learn_throughput.py); the samples do not depend on how the slots are spread
  num_workers: 2
  env_threads: 1
  finish_episodes: true
  exploration: {rate_begin: 1.0, rate_end: 0.2, anneal_samples: 64.0e+6}
# the update on both cores: it runs while the rollout processes wait (bench/
# learn_throughput.py on a quiet machine: 2,137 against 1,879 samples/s with 1); on a
# machine that other work keeps busy its threads wait on each other: set 1 there
torch_threads: 2
iterations: 100000
max_samples: 20.0e+6
checkpoint_every: 25
eval_every: 100
eval_episodes: 4
seed: 0
