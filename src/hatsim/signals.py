"""SIGINT and SIGTERM as exceptions, and sections of code that hold them until they end.

Python turns SIGINT into ``KeyboardInterrupt`` and lets SIGTERM kill the process at once,
without running ``finally`` blocks, so a run stopped by ``kill`` would leave its temporary
files behind. The command line installs :func:`install` : both signals then raise
:class:`Interrupted`, a ``BaseException`` (so ``except Exception`` does not swallow it, and
click does not turn it into its own "Aborted!"), and every ``finally`` runs.

:func:`held` is for the few steps that must not be cut in two (moving finished outputs into
place, removing temporary files): a signal that arrives inside it is acted on when it ends.
The library itself installs nothing: a Python user keeps Python's own handlers, and
:func:`held` re-raises the signal to whatever handler is in place.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)

EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
"""Exit status of a process ended by each signal (128 + the signal's number, as shells
report a process killed by it)."""


class Interrupted(BaseException):
    """The process received SIGINT or SIGTERM (``signum``)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_status(self) -> int:
        return EXIT_STATUS.get(self.signum, 128 + self.signum)


def _raise(signum, frame):
    raise Interrupted(signum)


def install() -> dict:
    """Make SIGINT and SIGTERM raise :class:`Interrupted` (the command line does this);
    return the handlers they had, for :func:`restore`."""
    return {s: signal.signal(s, _raise) for s in SIGNALS}


def restore(previous: dict) -> None:
    """Put back the handlers :func:`install` replaced (``hatsim.cli.main`` called from
    Python leaves the caller's handlers as they were)."""
    for s, h in previous.items():
        signal.signal(s, h)


@contextmanager
def held():
    """Hold SIGINT and SIGTERM while the block runs; act on the first one that arrived (with
    the handler that was in place before) when it ends.

    The block sees whether one arrived in the list it is given (``with held() as got:``), so
    it can undo what it did before the signal is acted on. Outside the main thread (where
    Python cannot set handlers) the block runs as it is.
    """
    got: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return
    previous = {s: signal.signal(s, lambda n, f: got.append(n)) for s in SIGNALS}
    try:
        yield got
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if got:
            signal.raise_signal(got[0])
