from pathlib import Path

import pytest
import yaml

CONFIGS = Path(__file__).parents[3] / "configs"


@pytest.fixture
def config_doc():
    """A config file of configs/ as a dict, to adjust before validating."""

    def load(name: str) -> dict:
        return yaml.safe_load((CONFIGS / name).read_text())

    return load
