"""Sweeps: a search over a job kind's config space, with seeds, an objective, a budget, a
sampler and a pruner (docs/sweeps.md). MuJoCo-free: the service imports it."""
