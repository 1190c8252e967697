"""hatsim: simulator of hybrid articulated heavy trucks (a diesel tractor with an e-trailer)."""

from hatsim.errors import HatsimInputError
from hatsim.road import Route, paper_profile
from hatsim.vehicle import Truck, preset

__version__ = "0.1.0"

__all__ = ["HatsimInputError", "Route", "Truck", "paper_profile", "preset", "__version__"]
