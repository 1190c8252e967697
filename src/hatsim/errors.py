"""Errors raised at hatsim's boundary.

Every bad input becomes a :class:`HatsimInputError` whose message names the source (file or
object), the field, the value and the allowed range. The CLI prints that message as one line on
stderr and exits with status 2.
"""

from __future__ import annotations

import numbers


def is_number(v) -> bool:
    """A real number given as one: True/False (which Python would read as 1/0) and numeric
    strings are not."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


class HatsimInputError(ValueError):
    """A user-supplied value is missing, malformed or outside its allowed range."""

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        self.source = source
        self.field = field
        prefix = f"{source}: " if source else ""
        super().__init__(prefix + message)


MAX_LISTED = 3
"""At most this many problems are listed in one message (a bad table gives one per row)."""


def from_validation_error(exc, source: str | None = None, prefix: str = "") -> HatsimInputError:
    """Turn a pydantic ``ValidationError`` into one readable :class:`HatsimInputError`.

    Parameters
    ----------
    exc : pydantic.ValidationError
    source : str, optional
        The file or object the values came from.
    prefix : str
        Dotted path to prepend to the field location (for nested models).
    """
    parts = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err.get("loc", ()))
        if prefix:
            loc = f"{prefix}.{loc}" if loc else prefix
        msg = err.get("msg", "invalid")
        msg = msg.removeprefix("Value error, ")
        if err.get("type") == "extra_forbidden":
            msg = "unknown field (check the spelling)"
        value = err.get("input")
        if isinstance(value, float):
            value = float(value)            # np.float64(1.5) -> 1.5 in the message
        if isinstance(value, dict):
            parts.append(f"{loc}: {msg}")
        else:
            parts.append(f"{loc} = {value!r}: {msg}")
    field = ".".join(str(p) for p in exc.errors()[0].get("loc", ())) if exc.errors() else None
    if len(parts) > MAX_LISTED:
        parts = parts[:MAX_LISTED] + [f"and {len(parts) - MAX_LISTED} more"]
    return HatsimInputError("; ".join(parts), source=source, field=field)
