# Runs in seconds: AMP on the walk clip (style reward only) with tiny networks.
env:
  id: mimic/HumanoidAMP-v0
  kwargs: {motion: walk, horizon: 2.0}
  action_scaling: none
algo:
  name: amp
  reward_range: [0.0, 1.0]
  minibatch_size: 64
  disc: {hidden: [32], batch_size: 64}
  expert_buffer: 1000
  agent_buffer: 1000
policy: {hidden: [32], value_hidden: [32]}
rollout: {samples_per_iter: 128, num_envs: 2, finish_episodes: true}
iterations: 2
checkpoint_every: 1
eval_episodes: 1
