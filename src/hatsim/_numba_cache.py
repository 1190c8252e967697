"""Where numba may keep hatsim's compiled code.

numba caches next to the sources (``__pycache__``) or, failing that, in the user's cache
folder. A user who runs a shared install (no write access to it) and has no writable home
(a service account) would get ``RuntimeError: cannot cache function`` on the first
simulation. :func:`ensure_cache_dir` then points ``NUMBA_CACHE_DIR`` at a per-user folder in
the system's temporary directory. It runs on ``import hatsim``, before the compiled modules
load; a ``NUMBA_CACHE_DIR`` the user set is left alone.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def _writable(folder: Path) -> bool:
    """Can a folder be created or written at ``folder`` (its nearest existing ancestor)?"""
    p = folder
    while not p.exists():
        if p.parent == p:
            return False
        p = p.parent
    return p.is_dir() and os.access(p, os.W_OK | os.X_OK)


def user_cache_dir() -> Path:
    """numba's user-wide cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``, then ``numba``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "numba"


def fallback_cache_dir() -> Path:
    import tempfile      # here: `import hatsim` (every command) seldom needs it

    uid = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return Path(tempfile.gettempdir()) / f"hatsim-numba-cache-{uid}"


def ensure_cache_dir(package_dir: Path) -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` to :func:`fallback_cache_dir` when numba could cache neither
    beside ``package_dir`` nor in :func:`user_cache_dir`; return the folder set, or None."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if _writable(package_dir / "__pycache__") or _writable(user_cache_dir()):
        return None
    folder = fallback_cache_dir()
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    cfg = sys.modules.get("numba.core.config")
    if cfg is not None:              # numba already imported: its config was read then
        cfg.CACHE_DIR = str(folder)
    return folder
