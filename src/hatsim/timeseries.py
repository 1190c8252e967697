"""A run's time series at the interval a user wants, and bounded in memory.

The loop records every step (:mod:`hatsim.sim.layout` ``OUTPUTS``). A user may want a row
every second or every 10 m instead (:class:`Decimator`), and a figure of a long route needs
a bounded number of points (:class:`Preview`). Both merge consecutive steps into one row by
the same rule (:func:`merge_rows`), which keeps what the KPIs read of a series: a merged row
lasts the steps' total ``dt_s``; its power, force, torque, speed-like and rate columns are the
steps' time-weighted means (so sum(P dt) of every energy term is unchanged, and its mean
acceleration is the speed change over its time); the columns that describe the end of a
step (:data:`AT_END`: time, distance, speed, elevation, SOC, gear, ...) are its last step's;
a flag is set when any of its steps had it.
"""

from __future__ import annotations

import re

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.sim.layout import OUTPUT_DTYPE

AT_END = ("time_s", "distance_m", "speed_mps", "target_speed_mps", "elevation_m", "gear",
          "clutch", "driver_mode", "soc", "em_thermal_state")
"""Columns a merged row takes from its last step: states at the end of a step, and codes
(gear, clutch, driver mode) that have no mean."""
FLAGS = tuple(n for n in OUTPUT_DTYPE.names if OUTPUT_DTYPE[n] == np.bool_)
"""Boolean columns: a merged row has the flag when any of its steps had it."""
MEANS = tuple(n for n in OUTPUT_DTYPE.names if n not in AT_END + FLAGS + ("dt_s",))
"""Columns a merged row takes as its steps' time-weighted mean."""


def merge_rows(records: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Merge runs of consecutive records into one record each (module docstring's rule).

    Parameters
    ----------
    records : array of OUTPUT_DTYPE
        Consecutive steps of a trip.
    starts : int array
        Index of each run's first record, increasing, ``starts[0] == 0``.
    """
    starts = np.asarray(starts, np.intp)
    out = np.zeros(starts.size, OUTPUT_DTYPE)
    if starts.size == 0:
        return out
    ends = np.append(starts[1:], records.size) - 1
    dt = records["dt_s"]
    dt_sum = np.add.reduceat(dt, starts)
    out["dt_s"] = dt_sum
    safe = np.where(dt_sum > 0, dt_sum, 1.0)
    for name in AT_END:
        out[name] = records[name][ends]
    for name in FLAGS:
        out[name] = np.logical_or.reduceat(records[name], starts)
    for name in MEANS:
        out[name] = np.add.reduceat(records[name] * dt, starts) / safe
    return out


_INTERVAL = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|m|km|min)\s*$")
_UNIT_FACTOR = {"s": ("s", 1.0), "min": ("s", 60.0), "m": ("m", 1.0), "km": ("m", 1000.0)}


def parse_interval(text: str | tuple[str, float] | None,
                   field: str = "--output-interval") -> tuple[str, float] | None:
    """``'step'`` (or None) -> None, every step; ``'1s'``, ``'0.5 s'``, ``'2min'`` -> ('s', x);
    ``'10m'``, ``'0.1km'`` -> ('m', x); a (kind, x) already parsed is returned as it is.
    Bad text raises :class:`HatsimInputError`."""
    if isinstance(text, tuple):
        return text
    if text is None or text.strip().lower() in ("", "step", "steps"):
        return None
    m = _INTERVAL.match(text.strip().lower())
    if m is None:
        raise HatsimInputError(f"{field} = {text!r} is not an output interval: give 'step', a "
                               "time ('1s', '2min') or a distance ('10m', '0.5km')", field=field)
    kind, factor = _UNIT_FACTOR[m.group(2)]
    value = float(m.group(1)) * factor
    lo, hi = (1e-3, 3600.0) if kind == "s" else (1e-3, 100_000.0)
    if not lo <= value <= hi:
        raise HatsimInputError(f"{field} = {text!r} is {value:g} {kind}, outside "
                               f"[{lo:g}, {hi:g}] {kind}", field=field)
    return kind, value


class Decimator:
    """Rows at an output interval from a trip's records given chunk by chunk.

    Each output row merges the steps that end in one interval ((k-1) x, k x] of time
    (``kind`` 's') or of distance ('m'); a standing time counts towards the distance interval
    it stands in. The rows of the interval still open at the end of a chunk wait for the
    next one (:meth:`feed`); :meth:`flush` gives the last. ``interval`` None passes every
    step through.
    """

    def __init__(self, interval: tuple[str, float] | None):
        self.interval = interval
        self._held = np.zeros(0, OUTPUT_DTYPE)

    def feed(self, records: np.ndarray) -> np.ndarray:
        """The rows completed by these records (the next ones of the trip)."""
        if self.interval is None:
            return records
        recs = np.concatenate((self._held, records)) if self._held.size else records
        if recs.size == 0:
            return recs
        kind, x = self.interval
        key = recs["time_s"] if kind == "s" else recs["distance_m"]
        # the interval a step ends in; the tolerance keeps a step ending on k x (to
        # rounding) in the k-th
        group = np.ceil(key / x - 1e-6).astype(np.int64)
        starts = np.flatnonzero(np.diff(group, prepend=group[0] - 1))
        last = starts[-1]
        self._held = recs[last:].copy()
        return merge_rows(recs[:last], starts[:-1])

    def flush(self) -> np.ndarray:
        """The last row (the interval the trip ended in)."""
        if self.interval is None or self._held.size == 0:
            return np.zeros(0, OUTPUT_DTYPE)
        held, self._held = self._held, np.zeros(0, OUTPUT_DTYPE)
        return merge_rows(held, np.array([0]))


class Preview:
    """At most ``max_rows`` rows of a series of any length, for figures: rows are kept as they
    come until there are more than ``max_rows``; then every two are merged into one
    (:func:`merge_rows`) and from then on every 2, 4, ... incoming rows make one."""

    def __init__(self, max_rows: int = 20_000):
        self.max_rows = max(int(max_rows), 2)
        self.factor = 1
        self._chunks: list[np.ndarray] = []
        self._rows = 0
        self._held = np.zeros(0, OUTPUT_DTYPE)

    def feed(self, records: np.ndarray) -> None:
        recs = np.concatenate((self._held, records)) if self._held.size else records
        whole = recs.size - recs.size % self.factor
        self._held = recs[whole:].copy()
        self._add(self._merged(recs[:whole], self.factor))

    def _merged(self, recs, factor):
        if factor == 1:
            return recs.copy()
        return merge_rows(recs, np.arange(0, recs.size, factor))

    def _add(self, rows) -> None:
        if rows.size:
            self._chunks.append(rows)
            self._rows += rows.size
        while self._rows > self.max_rows:
            allrows = np.concatenate(self._chunks)
            whole = allrows.size - allrows.size % 2
            merged = self._merged(allrows[:whole], 2)
            # an odd last row waits with the held ones for the next (doubled) factor: it is
            # merged with rows already at that factor, so it is kept as a row of its own
            self._chunks = [merged] + ([allrows[whole:]] if whole < allrows.size else [])
            self._rows = sum(c.size for c in self._chunks)
            self.factor *= 2

    def records(self) -> np.ndarray:
        """The rows kept, the steps not yet merged included as they are."""
        parts = self._chunks + ([self._held] if self._held.size else [])
        return np.concatenate(parts) if parts else np.zeros(0, OUTPUT_DTYPE)

    @property
    def reduced(self) -> bool:
        """True when rows were merged (the preview is coarser than its input)."""
        return self.factor > 1

