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


@pytest.fixture(scope="session", autouse=True)
def _table_cache_of_this_session(tmp_path_factory):
    """The fuel and loss tables' disk cache (hatsim._table_cache) in a folder of the test
    session's own (and of the processes it starts), not the user's: a test never meets
    tables another version left."""
    old = os.environ.get("HATSIM_CACHE_DIR")
    os.environ["HATSIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("hatsim-cache"))
    yield
    if old is None:
        os.environ.pop("HATSIM_CACHE_DIR", None)
    else:
        os.environ["HATSIM_CACHE_DIR"] = old
