"""Jobs: the kinds of work MimicLab runs, their configuration schemas, and run directories.

Config models import no MuJoCo or torch, so the API can validate submissions and publish
their JSON schema; a kind's run function is imported only when the job runs.
"""

from mimic.jobs.kinds import JobKind, get_kind, job_kinds, validate_config
from mimic.jobs.rundir import RunDir

__all__ = ["JobKind", "RunDir", "get_kind", "job_kinds", "validate_config"]
