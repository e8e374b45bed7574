"""The dashboard's generated API types (frontend/src/api-types.ts) match the API as it is: the
OpenAPI document is written and run through the pinned openapi-typescript, as `make
api-types` does, and the result must equal the committed file."""

import subprocess
from pathlib import Path

from backend.openapi import main, openapi_document

FRONTEND = Path(__file__).resolve().parents[2] / "frontend"


def test_the_generated_api_types_match_the_api(tmp_path):
    doc, out = tmp_path / "openapi.json", tmp_path / "api-types.ts"
    assert main([str(doc)]) == 0
    subprocess.run(
        ["npx", "--no-install", "openapi-typescript", str(doc), "-o", str(out)],
        cwd=FRONTEND, check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    committed = (FRONTEND / "src" / "api-types.ts").read_text()
    assert out.read_text() == committed, "the API changed: run `make api-types` and commit"


def test_the_document_names_the_dashboards_schemas():
    schemas = openapi_document()["components"]["schemas"]
    assert {"JobDetail", "JobRow", "MetricNameOut", "PolicyOut", "SweepDetail"} <= set(schemas)
