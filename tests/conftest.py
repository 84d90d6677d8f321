"""Shared fixtures for the whole suite."""

import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI runs the property tests on fixed examples so a run cannot flake; locally they explore.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def configs_dir() -> Path:
    return ROOT / "configs"
