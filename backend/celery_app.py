"""The Celery app: one task, `mimiclab.run_job(job_id)`; the broker only wakes workers.

The API publishes with it (backend.queue) and the worker registers its task on it
(worker.tasks): it lives in backend so that the worker depends on backend, never the reverse.
It must stay free of torch and MuJoCo.
Embedded mode uses kombu's filesystem transport (no server; revoke works; polled every 50 ms).
With Redis the visibility timeout is longer than any job may run, so a running job's message
is never redelivered; a job whose worker dies is re-queued by reconciliation instead.
"""

from celery import Celery

from backend.settings import Settings

RUN_JOB = "mimiclab.run_job"


def make_celery(settings: Settings) -> Celery:
    if settings.embedded_broker:
        queue_dir = settings.broker_folder / "queue"
        settings.home.mkdir(mode=0o700, parents=True, exist_ok=True)  # as the database's
        queue_dir.mkdir(parents=True, exist_ok=True)
        transport = {
            "data_folder_in": str(queue_dir),
            "data_folder_out": str(queue_dir),
            # exchange tables; kombu's default is ./control in whatever directory we run from
            "control_folder": str(settings.broker_folder / "control"),
            "store_processed": False,
            "polling_interval": 0.05,
        }
    else:
        transport = {"visibility_timeout": settings.visibility_timeout_s}
    app = Celery("mimiclab", broker=settings.broker, set_as_current=False)
    app.conf.update(
        broker_transport_options=transport,
        broker_connection_retry_on_startup=True,
        task_default_queue=settings.queue,
        task_acks_late=True,  # a message is acknowledged when its job ends, not when it starts
        task_ignore_result=True,  # the jobs table holds every outcome
        worker_prefetch_multiplier=1,  # a busy worker holds no second job
        worker_concurrency=settings.worker_concurrency,
        worker_cancel_long_running_tasks_on_connection_loss=True,
        task_publish_retry_policy={
            "max_retries": 2,
            "interval_start": 0,
            "interval_step": 0.2,
            "interval_max": 0.5,
        },
        worker_hijack_root_logger=False,
    )
    return app
