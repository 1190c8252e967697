"""Shared test fixtures: where the VECTO reference data lives."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HATSIM_SHARED", REPO.parent / "shared"))
VECTO_DIR = SHARED / "data" / "vecto"


@pytest.fixture(scope="session")
def vecto_dir() -> Path:
    """The VECTO reference data folder; tests that need it skip when it is absent."""
    if not VECTO_DIR.is_dir():
        pytest.skip(f"VECTO reference data not found at {VECTO_DIR} "
                    "(set HATSIM_SHARED to the folder holding data/vecto)")
    return VECTO_DIR
