"""A progress bar for commands that take more than a second, on a terminal only.

The command line's ``run`` and ``compare`` count their phases (reading the
scenario, each simulation, each output file) through :class:`Phases`. The bar (rich's, on
stderr, cleared when done) appears only when stderr is a terminal, ``--quiet`` is not given
and the command is still at work after :data:`DELAY_S`; piped or redirected output never
holds it.
"""

from __future__ import annotations

import os
import sys
import threading

DELAY_S = float(os.environ.get("HATSIM_PROGRESS_DELAY_S", "1.0"))
"""A command that ends sooner shows no bar (``$HATSIM_PROGRESS_DELAY_S`` sets it, e.g. to 0
to see the bar at once)."""


def wanted(quiet: bool = False, stream=None) -> bool:
    """Whether a bar may be shown: not ``quiet`` and ``stream`` (stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return not quiet and stream.isatty()
    except (AttributeError, ValueError):
        return False


class Phases:
    """Phases of a command, counted on a bar shown after :data:`DELAY_S` (when enabled).

    ``with Phases(total, enabled) as ph: ph.start("simulating"); ...`` — each
    :meth:`start` ends the phase before it. Disabled, it does nothing (and imports
    nothing).
    """

    def __init__(self, total: int, enabled: bool, delay_s: float | None = None):
        self.total = max(int(total), 1)
        self.enabled = enabled
        self.delay_s = DELAY_S if delay_s is None else delay_s
        self._done = -1
        self._label = ""
        self._bar = None
        self._task = None
        self._timer = None
        self._lock = threading.Lock()

    def __enter__(self):
        if self.enabled:
            self._timer = threading.Timer(self.delay_s, self._show)
            self._timer.daemon = True
            self._timer.start()
        return self

    def _show(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        with self._lock:
            if self._timer is None:                 # already finished
                return
            self._bar = Progress(TextColumn("hatsim: {task.description}"), BarColumn(),
                                 TextColumn("{task.completed}/{task.total}"),
                                 TimeElapsedColumn(), console=Console(stderr=True),
                                 transient=True)
            self._task = self._bar.add_task(self._label, total=self.total,
                                            completed=max(self._done, 0))
            self._bar.start()

    def add(self, n: int) -> None:
        """``n`` more phases than counted so far (the output files, once they are known)."""
        with self._lock:
            self.total += int(n)
            if self._bar is not None:
                self._bar.update(self._task, total=self.total)

    def start(self, label: str) -> None:
        """Begin the next phase (``label``: what it does)."""
        with self._lock:
            self._done += 1
            self._label = label
            if self._bar is not None:
                self._bar.update(self._task, description=label,
                                 completed=min(self._done, self.total))

    def __exit__(self, *exc) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            if self._bar is not None:
                self._bar.stop()
                self._bar = None
