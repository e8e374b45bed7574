"""Schemathesis generates requests from the OpenAPI schema; none may produce a 5xx.
Runs on both backends with a real token (PostgreSQL is the stricter: NUL bytes, int ranges)."""

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error

from backend import lifecycle
from backend.models import Experiment


def test_no_server_errors(service):
    with service.db.session() as s:  # something to find at small ids
        s.add(Experiment(name="seed"))
        for kind in ("render", "synthetic"):
            lifecycle.create_job(s, kind, {}, max_attempts=1)
    schema = schemathesis.openapi.from_asgi("/api/openapi.json", service.client.app)
    # the live stream of a job that never finishes (no worker here) never ends
    schema = schema.exclude(path_regex="/stream$")
    tested = []
    for result in schema.get_all_operations():
        operation = result.ok()

        @given(case=operation.as_strategy())
        @settings(
            max_examples=15,
            deadline=None,
            suppress_health_check=list(HealthCheck),
            derandomize=True,
            database=None,
        )
        def no_5xx(case) -> None:
            case.call_and_validate(headers=service.auth, checks=[not_a_server_error])

        no_5xx()
        tested.append(operation.label)
    assert len(tested) >= 20
