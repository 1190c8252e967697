"""The compiled kernel's cache is keyed on every source compiled into it."""

from __future__ import annotations

import numba
import pytest

from hatsim import _kernel as K


@pytest.mark.skipif(numba.config.DISABLE_JIT, reason="no compiled kernel without the JIT")
def test_kernel_cache_stamp_covers_the_physics_sources():
    # numba would stamp the cache with _kernel.py alone; an edit to an inlined physics helper
    # must invalidate it too (the digest covers _kernel.py and physics/*.py)
    for f in (K.run_kernel, K.choose_gear, K.solve_engine_limit, K.brake_envelope):
        loc = f._cache._impl._locator
        assert getattr(loc, "_hatsim_kernel", False), type(loc).__name__
        stamp = loc.get_source_stamp()
        assert stamp[1] == K._SOURCES_DIGEST and len(K._SOURCES_DIGEST) == 64
