# TRPO on InvertedPendulum-v5 (docs/deepmimic-reference.md §13): δ 0.01, 10 CG steps, backtrack 0.8.
env: {id: InvertedPendulum-v5}
algo: {name: trpo, gamma: 0.99, lam: 0.97, max_kl: 0.01, critic_lr: 1.0e-3, critic_epochs: 5,
       minibatch_size: 128}
policy: {hidden: [64, 64], value_hidden: [64, 64], activation: tanh, init_std: 0.5,
         learn_std: true}
rollout: {samples_per_iter: 1024, num_envs: 4}
iterations: 60
checkpoint_every: 20
eval_episodes: 5
