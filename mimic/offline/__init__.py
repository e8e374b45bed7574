"""Offline imitation (docs/offline/README.md): behaviour datasets from training
checkpoints, an observation-only expert set from the clip, a dynamics ensemble, a Gymnasium
env that steps it (`mimic/SimEnv-v0`), MILO and behaviour-cloning baselines.

    config.py             the stages' pydantic configs (torch-free; the API validates with them)
    episodes.py           behaviour episodes (OfflineDataset) in memory and in their .pt file
    dataset.py            behaviour datasets: per-checkpoint statistics, bands, Table 6.1 stats
    minari_io.py          the same datasets in the Farama Minari format
    expert_set.py         (s, s') from kinematic playback of the clip
    dynamics.py           the DenseNet-style MLP ensemble, its training and replay error
    model_termination.py  falls and runaway velocities from a predicted observation
    sim_env.py            `mimic/SimEnv-v0`
    discriminators.py     (s, s') features, RFF + closed-form MMD witness, neural discriminator
    milo.py               the MILO loop (Algorithm 4.1 with eq. 6.1)
    bc_baseline.py        behaviour cloning on a dataset
    stages.py             the job run functions of kinds dataset, dynamics, milo, bc
"""
