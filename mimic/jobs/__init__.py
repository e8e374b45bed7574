"""Jobs: the kinds of work MimicLab runs, their configuration schemas, and the adapters that
run them (learning.py the online learners, offline.py the offline stages, study.py a study of
stages; synthetic, play, render). Run directories and the stop protocol are mimic.runs.

Config models import no MuJoCo or torch, so the API can validate submissions and publish
their JSON schema; a kind's run function is imported only when the job runs.
"""

from mimic.jobs.kinds import JobKind, get_kind, job_kinds, validate_config

__all__ = ["JobKind", "get_kind", "job_kinds", "validate_config"]
