"""hatsim: simulator of hybrid articulated heavy trucks (a diesel tractor with an e-trailer)."""

from pathlib import Path as _Path

from hatsim._numba_cache import ensure_cache_dir as _ensure_cache_dir

_ensure_cache_dir(_Path(__file__).resolve().parent)

from hatsim.errors import HatsimInputError  # noqa: E402 (after the numba cache set-up)
from hatsim.road import Route, paper_profile  # noqa: E402
from hatsim.vehicle import Truck, preset  # noqa: E402

__version__ = "0.1.0"

__all__ = ["HatsimInputError", "Route", "Truck", "paper_profile", "preset", "__version__"]
