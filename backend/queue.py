"""Publishing job messages and asking the broker how many wait."""

from functools import cached_property

from backend.celery_app import RUN_JOB, make_celery
from backend.settings import Settings


class JobQueue:
    def __init__(self, settings: Settings):
        self.settings = settings

    @cached_property
    def app(self):
        return make_celery(self.settings)

    def publish(self, job_id: int) -> None:
        """Raises on a broker that cannot be reached (after a short retry)."""
        self.app.send_task(RUN_JOB, args=[job_id], queue=self.settings.queue)

    def depth(self) -> int:
        """Messages waiting in the job queue (not counting ones a worker holds)."""
        with self.app.connection_for_write() as conn:
            ok = conn.default_channel.queue_declare(queue=self.settings.queue)
            return int(ok.message_count)

    def ping(self) -> None:
        """Raises when the broker cannot be reached."""
        with self.app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=2)
