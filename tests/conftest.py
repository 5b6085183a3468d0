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


@pytest.fixture(scope="session")
def sevenscenes_seq() -> Path:
    """The real 7-Scenes sequence of ``shared/data/tof`` (700 frames, read-only)."""
    root = shared_data_dir() / "tof" / "7scenes_tsdf1000_seg0000_0699"
    if not (root / "depth").is_dir() or not (root / "pose").is_dir():
        pytest.skip(f"real data not found: {root}/depth (optional; see tests/conftest.py)")
    return root
