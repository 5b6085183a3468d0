"""Shared fixtures: where the optional real data lives."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path:
    """``$CINAV_SHARED_DATA`` or ``<repo>/../shared/data`` (read-only, never copied here)."""
    env = os.environ.get("CINAV_SHARED_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def gardens_point() -> Path:
    root = shared_data_dir() / "places" / "gardens_point_walking"
    if not (root / "day_left").is_dir():
        pytest.skip(f"real data not found: {root}/day_left (optional; see tests/conftest.py)")
    return root
