import os

os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_terminal_summary(terminalreporter):
    """Name the PostgreSQL and Redis the run used: its own throwaway servers unless
    MIMICLAB_TEST_PG / MIMICLAB_TEST_REDIS named others (backend/testing.py)."""
    # imported at the end, so a run of engine tests alone loads no service code while it runs
    from backend.testing import session_servers

    for line in session_servers():
        terminalreporter.write_line(f"test servers: {line}")
