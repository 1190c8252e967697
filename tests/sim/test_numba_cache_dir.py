"""A shared install run by a user who can write neither beside it nor in a home cache."""

from __future__ import annotations

import tempfile
from pathlib import Path

from hatsim import _numba_cache as nc


def test_fallback_only_when_numba_could_not_cache(monkeypatch, tmp_path):
    import numba.core.config as cfg

    monkeypatch.setattr(cfg, "CACHE_DIR", cfg.CACHE_DIR)      # restored after the test
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(nc, "_writable", lambda p: False)
    got = nc.ensure_cache_dir(tmp_path / "pkg")
    assert got == nc.fallback_cache_dir() and got.parent == Path(tempfile.gettempdir())
    import os

    assert os.environ["NUMBA_CACHE_DIR"] == str(got) == cfg.CACHE_DIR
    # a folder the user chose is kept
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert nc.ensure_cache_dir(tmp_path / "pkg") is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    # writable beside the package (the usual case): nothing is set
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setattr(nc, "_writable", lambda p: True)
    assert nc.ensure_cache_dir(tmp_path / "pkg") is None
    assert "NUMBA_CACHE_DIR" not in os.environ


def test_writable_walks_up_to_an_existing_folder(tmp_path):
    assert nc._writable(tmp_path / "a" / "b")
    f = tmp_path / "file"
    f.write_text("x")
    assert not nc._writable(f / "sub")
