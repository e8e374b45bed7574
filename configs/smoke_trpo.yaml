# Runs in seconds: TRPO on InvertedPendulum-v5 with tiny networks (CI smoke test).
env: {id: InvertedPendulum-v5}
algo: {name: trpo, max_kl: 0.01, critic_epochs: 2, minibatch_size: 64}
policy: {hidden: [16], value_hidden: [16], activation: tanh, init_std: 0.5, learn_std: true}
rollout: {samples_per_iter: 256, num_envs: 2}
iterations: 3
checkpoint_every: 2
eval_episodes: 1
