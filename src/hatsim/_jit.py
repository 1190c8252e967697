"""numba's ``register_jitable`` without importing numba until something compiles.

The physics modules' scalar functions are plain Python registered with numba so that the
compiled loop calls the same source. Importing numba costs a noticeable share of a second;
validating a truck (``hatsim presets``, a scenario's errors) calls these functions as plain
Python and needs none of it. :func:`register_jitable` therefore registers a function with
numba at once when numba is loaded, and otherwise keeps it and registers it the moment numba
finishes loading, whoever loads it (an import hook on ``numba.extending``, which ``import
numba`` loads), so any compilation sees every function registered.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys

_PENDING: list = []
_TARGET = "numba.extending"


def _flush() -> None:
    from numba.extending import register_jitable as register

    while _PENDING:
        register(_PENDING.pop(0))


def register_jitable(fn):
    """``numba.extending.register_jitable(fn)``, now or as soon as numba is loaded; returns
    ``fn`` itself (as numba does), callable from Python either way."""
    mod = sys.modules.get(_TARGET)
    if mod is not None and hasattr(mod, "register_jitable"):
        return mod.register_jitable(fn)
    _PENDING.append(fn)
    _install_hook()
    return fn


class _Loader(importlib.abc.Loader):
    def __init__(self, inner):
        self._inner = inner

    def create_module(self, spec):
        return self._inner.create_module(spec)

    def exec_module(self, module):
        self._inner.exec_module(module)
        _flush()


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name != _TARGET:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader)
        return spec


_HOOK = _Finder()


def _install_hook() -> None:
    if _HOOK not in sys.meta_path:
        sys.meta_path.insert(0, _HOOK)
