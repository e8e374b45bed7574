"""Publishing job messages and asking the broker how many wait.

Two queues: a job whose config asks for `device: cuda` goes to the gpu queue, which only
workers started for it consume (`mimiclab worker --queues gpu`, or a worker that finds a CUDA
device); every other job to the cpu queue. Which one is read from the job's config each time
it is sent, so a re-queued job goes back where it came from.
"""

from functools import cached_property
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.celery_app import RUN_JOB, make_celery
from backend.models import Job
from backend.settings import Settings

KINDS = ("cpu", "gpu")


def queue_kind(config: dict[str, Any]) -> str:
    return "gpu" if config.get("device") == "cuda" else "cpu"


def queue_kinds(s: Session, job_ids: list[int]) -> dict[int, str]:
    """The queue of each job (a job that is gone: cpu)."""
    rows = s.execute(select(Job.id, Job.config).where(Job.id.in_(job_ids))).all()
    found = {job_id: queue_kind(config or {}) for job_id, config in rows}
    return {job_id: found.get(job_id, "cpu") for job_id in job_ids}


class JobQueue:
    def __init__(self, settings: Settings):
        self.settings = settings

    @cached_property
    def app(self):
        return make_celery(self.settings)

    def publish(self, job_id: int, kind: str = "cpu") -> None:
        """Send the job to the `kind` queue; raises on a broker that cannot be reached (after
        a short retry)."""
        self.app.send_task(RUN_JOB, args=[job_id], queue=self.settings.queue_name(kind))

    def depth(self) -> int:
        """Messages waiting in the job queues (not counting ones a worker holds)."""
        with self.app.connection_for_write() as conn:
            return sum(
                int(
                    conn.default_channel.queue_declare(
                        queue=self.settings.queue_name(k)
                    ).message_count
                )
                for k in KINDS
            )

    def ping(self) -> None:
        """Raises when the broker cannot be reached."""
        with self.app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=2)
