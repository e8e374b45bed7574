"""The API's OpenAPI document, written without a running service, for the dashboard's generated
TypeScript types (frontend/src/api-types.ts, `make api-types`; a test checks they match).

    .venv/bin/python -m backend.openapi OUT.json
"""

import json
import sys
import tempfile
from pathlib import Path


def openapi_document() -> dict:
    """The document `GET /api/openapi.json` serves, from an app on a throwaway home."""
    from backend.app import create_app
    from backend.settings import Settings

    with tempfile.TemporaryDirectory() as home:
        app = create_app(Settings(home=Path(home)))
        try:
            return app.openapi()
        finally:
            app.state.db.dispose()


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m backend.openapi OUT.json", file=sys.stderr)
        return 2
    Path(argv[0]).write_text(json.dumps(openapi_document(), indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
