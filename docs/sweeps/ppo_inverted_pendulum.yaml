# PPO on Gymnasium's InvertedPendulum-v5 (configs/ppo_inverted_pendulum.yaml): the actor's
# step size at three log-spaced values × three seeds, on the embedded service:
#   mimiclab serve   and then   mimiclab sweep submit docs/sweeps/ppo_inverted_pendulum.yaml
name: PPO InvertedPendulum actor_lr
base:
  kind: train
  config:
    env: {id: InvertedPendulum-v5}
    algo: {name: ppo, gamma: 0.99, lam: 0.95, epochs: 5, minibatch_size: 64, actor_lr: 3.0e-4,
           critic_lr: 1.0e-3, actor_weight_decay: 0.0}
    policy: {hidden: [64, 64], value_hidden: [64, 64], activation: tanh, init_std: 0.5,
             learn_std: true}
    rollout: {samples_per_iter: 1024, num_envs: 4}
    iterations: 40
    checkpoint_every: 10
    eval_episodes: 5
space:
  algo.actor_lr: {low: 3.0e-5, high: 3.0e-3, log: true, num: 3}
seeds: [0, 1, 2]
objective: {metric: episode_return, mode: last, direction: max}
budget: {concurrency: 3}
sampler: {type: grid}
