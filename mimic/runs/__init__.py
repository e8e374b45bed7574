"""Runs on the engine's ground floor: the run directory (every path the worker and the API
read), the context a run function gets and the stop protocol, the exit statuses. It imports
no learner, env or job kind, so every package of the engine can build on it."""
