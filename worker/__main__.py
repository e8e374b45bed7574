"""`python -m worker` (or `mimiclab worker`): one Celery worker consuming the job queue."""

import os
import socket
import sys


def main(argv: list[str] | None = None) -> None:
    from worker.tasks import app, settings

    node = f"mimiclab-{os.getpid()}@{socket.gethostname()}"
    app.worker_main(
        [
            "worker",
            "--loglevel=INFO",
            f"--hostname={node}",
            f"--queues={settings.queue}",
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
