"""`python -m worker` (or `mimiclab worker [--queues cpu,gpu]`): one Celery worker consuming
the job queues of `worker_queues` (backend/queue.py); unset, the gpu queue too where torch
sees a CUDA device."""

import os
import socket
import sys


def main(argv: list[str] | None = None) -> None:
    from backend.ownership import WORKER_PID, mark_owner, reap_orphans
    from worker.device import consumed_queues
    from worker.tasks import app, settings

    # what this worker starts carries its pid; what a dead worker of this home left is ended
    mark_owner(WORKER_PID, settings.home)
    reap_orphans(settings.home, settings.cancel_grace_s + 15)
    node = f"mimiclab-{os.getpid()}@{socket.gethostname()}"
    queues = ",".join(settings.queue_name(k) for k in consumed_queues(settings.worker_queues))
    app.worker_main(
        [
            "worker",
            "--loglevel=INFO",
            f"--hostname={node}",
            f"--queues={queues}",
            f"--concurrency={settings.worker_concurrency}",
            "--pool=prefork",  # tasks run in a child; the main process keeps the broker link
            "--without-gossip",
            "--without-mingle",
            "--without-heartbeat",  # the workers table carries our heartbeat
            *(argv if argv is not None else sys.argv[1:]),
        ]
    )


if __name__ == "__main__":
    main()
