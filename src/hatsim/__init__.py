"""hatsim: simulator of hybrid articulated heavy trucks (a diesel tractor with an e-trailer).

The public API:

- ``preset(name)``, ``Truck`` and the other parameter models (:mod:`hatsim.vehicle`),
  ``Driver`` and ``SimOptions`` (:mod:`hatsim.params`);
- ``Route``, ``paper_profile`` (:mod:`hatsim.road`);
- ``simulate(truck, route, strategy, driver, options)`` -> ``Result`` (:mod:`hatsim.sim`);
- ``load_scenario(path)`` (:mod:`hatsim.io.scenario`);
- ``sweep(sweep_file, out)`` -> DataFrame, a row per point (:mod:`hatsim.sweeps`);
- strategies: ``hatsim.strategies`` (``Strategy``, ``register``, ``decision``).

Everything but the errors is imported on first use, so ``import hatsim`` (and ``hatsim
--help``) stays light.
"""

from pathlib import Path as _Path

from hatsim._numba_cache import ensure_cache_dir as _ensure_cache_dir

_ensure_cache_dir(_Path(__file__).resolve().parent)

from hatsim.errors import HatsimInputError  # noqa: E402 (after the numba cache set-up)

__version__ = "0.1.0"

# numpy, pydantic and what comes after them load on first use: `hatsim --help` needs none
_LAZY = {"Route": ("hatsim.road", "Route"), "paper_profile": ("hatsim.road", "paper_profile"),
         "Truck": ("hatsim.vehicle", "Truck"), "preset": ("hatsim.vehicle", "preset"),
         "simulate": ("hatsim.sim", "simulate"), "Result": ("hatsim.sim", "Result"),
         "Driver": ("hatsim.params", "Driver"), "SimOptions": ("hatsim.params", "SimOptions"),
         "load_scenario": ("hatsim.io.scenario", "load_scenario"),
         "sweep": ("hatsim.sweeps", "sweep")}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hatsim' has no attribute {name!r}")


__all__ = ["Driver", "HatsimInputError", "Result", "Route", "SimOptions", "Truck",
           "load_scenario", "paper_profile", "preset", "simulate", "sweep", "__version__"]
