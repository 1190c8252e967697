"""A cache on disk for the tables built from triangulated maps (fuel map, loss maps).

Building the compiled loop's fuel and loss tables triangulates each map (``scipy.spatial.
Delaunay``) and reads the triangles at hundreds of grid points. That costs little next to a
long simulation but most of a short command's time: importing ``scipy.spatial`` alone is a
quarter of a second. The tables depend on nothing but the map-building code, the library
versions and the inputs, so :func:`cached_arrays` keeps each built set of arrays as an
uncompressed ``.npz`` file: a command that meets the same truck again loads the very bytes it
would have computed, and does not import ``scipy.spatial`` at all.

The key is the SHA-256 of the kind of table, the inputs (a JSON text the caller gives), the
numpy and scipy versions and the source of the modules that build the tables
(:data:`KEY_SOURCES`); an edit to any of them gives new keys, never a stale table.

Where: ``$HATSIM_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/hatsim`` (or
``~/.cache/hatsim``), else a per-user folder in the system's temporary directory; the tables
go in its ``tables/`` folder. ``HATSIM_CACHE_DIR=off`` switches the cache off. A folder that
cannot be written, a file that cannot be read, or one that is damaged only means that the
tables are built as without a cache (and the file rewritten). Files are written under a
temporary name and renamed, so a reader never sees half a file; at most :data:`MAX_FILES`
are kept, the oldest removed first.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Callable

import numpy as np

from hatsim._numba_cache import _writable

_PACKAGE = Path(__file__).resolve().parent

KEY_SOURCES = ("_table_cache.py", "vehicle.py", "params.py", "physics", "sim/build.py")
"""Files and folders (under the package) whose source is part of every key: the code that
builds or validates what goes into the tables."""

MAX_FILES = 256
"""Files kept in the cache folder; beyond that the least recently written go."""

_DIGEST = None


def _sources_digest() -> str:
    global _DIGEST
    if _DIGEST is None:
        h = hashlib.sha256()
        for name in KEY_SOURCES:
            p = _PACKAGE / name
            for f in (sorted(p.rglob("*.py")) if p.is_dir() else [p]):
                h.update(str(f.relative_to(_PACKAGE)).encode())
                h.update(f.read_bytes())
        _DIGEST = h.hexdigest()
    return _DIGEST


def _versions() -> str:
    from scipy import __version__ as scipy_version

    return f"numpy {np.__version__}; scipy {scipy_version}"


def cache_dir() -> Path | None:
    """The folder the tables go in (``.../tables``), or None when the cache is off."""
    env = os.environ.get("HATSIM_CACHE_DIR")
    if env is not None and env.strip().lower() == "off":
        return None
    if env:
        return Path(env) / "tables"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    home = Path(base) / "hatsim"
    if _writable(home):
        return home / "tables"
    import tempfile

    uid = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return Path(tempfile.gettempdir()) / f"hatsim-cache-{uid}" / "tables"


def key_of(kind: str, inputs: str) -> str:
    """The cache key (hex SHA-256) of tables of ``kind`` built from ``inputs``."""
    h = hashlib.sha256()
    for part in (kind, _versions(), _sources_digest(), inputs):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _load(path: Path, names: tuple[str, ...] | None) -> dict[str, np.ndarray] | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        return None
    except Exception:               # damaged, truncated or not ours: build instead
        return None
    if names is not None and set(arrays) != set(names):
        return None
    return arrays


def _store(folder: Path, path: Path, arrays: dict[str, np.ndarray]) -> None:
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{path.stem}.{os.getpid()}.tmp.npz"
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
        tmp = None
        _prune(folder)
    except OSError:
        pass                        # no cache here: the tables were built all the same
    finally:
        if tmp is not None:
            try:
                tmp.unlink()
            except OSError:
                pass


def _prune(folder: Path) -> None:
    files = [p for p in folder.glob("*.npz") if not p.name.startswith(".")]
    if len(files) <= MAX_FILES:
        return
    def mtime(p):
        try:
            return p.stat().st_mtime
        except OSError:
            return 0.0
    for p in sorted(files, key=mtime)[:len(files) - MAX_FILES]:
        try:
            p.unlink()
        except OSError:
            pass


def cached_arrays(kind: str, inputs: str, build: Callable[[], dict[str, np.ndarray]],
                  names: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The arrays ``build()`` returns for ``inputs``, from the cache when they are there.

    Parameters
    ----------
    kind : str
        What the tables are (part of the key and of the file name).
    inputs : str
        Everything the tables depend on besides the code and the library versions, as text
        (e.g. a model's JSON).
    build : callable
        Builds the arrays (name -> numpy array, no object arrays); its errors propagate and
        nothing is stored.
    names : tuple of str, optional
        The names ``build`` returns; a cached file with other names is rebuilt.

    Returns
    -------
    dict of numpy arrays
        Equal, dtype, shape and bytes, to what ``build()`` gives (writable copies).
    """
    folder = cache_dir()
    if folder is None:
        return build()
    path = folder / f"{kind}-{key_of(kind, inputs)}.npz"
    arrays = _load(path, names)
    if arrays is not None:
        return arrays
    arrays = build()
    _store(folder, path, arrays)
    return arrays
