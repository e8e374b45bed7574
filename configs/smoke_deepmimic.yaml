# Runs in seconds: DeepMimic (PPO on the imitate env, walk clip) with tiny networks.
env:
  id: mimic/HumanoidImitate-v0
  kwargs: {motion: walk, horizon: 2.0}
  action_scaling: none
algo: {name: ppo, gamma: 0.95, reward_range: [0.0, 1.0], minibatch_size: 64}
policy: {hidden: [32], value_hidden: [32]}
rollout: {samples_per_iter: 128, num_envs: 2, finish_episodes: true}
iterations: 2
checkpoint_every: 1
eval_episodes: 1
