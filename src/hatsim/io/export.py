"""Writers at the edge: time series (Parquet/CSV), KPIs (JSON), all-or-nothing.

Outputs are first written into a temporary folder inside the target and moved into place only
when every file has been written, so a failure or a signal never leaves a half-written output
(:func:`write_atomically`).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

from hatsim.errors import HatsimInputError


def json_safe(obj):
    """Replace NaN/inf by None and numpy scalars by Python numbers, recursively."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        try:
            obj = obj.item()
        except (ValueError, AttributeError):
            pass
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(kpis: dict) -> str:
    return json.dumps(json_safe(kpis), indent=2, sort_keys=False)


def _missing_folders(folder: Path) -> list[Path]:
    """The folders that creating ``folder`` would create, deepest first."""
    missing = []
    p = folder.absolute()
    while not p.exists() and p.parent != p:
        missing.append(p)
        p = p.parent
    return missing


def _remove_created(created: list[Path]) -> None:
    """Remove the folders a failed write created (deepest first), if they are still empty."""
    for folder in created:
        try:
            folder.rmdir()
        except OSError:
            break


def _check_targets(out_dir: Path, names) -> None:
    """Refuse targets that cannot be replaced (a folder, a read-only file), before anything
    is moved."""
    for name in names:
        target = out_dir / name
        if target.is_dir() or (target.exists() and not os.access(target, os.W_OK)):
            raise HatsimInputError(f"{name} is {'a folder' if target.is_dir() else 'read-only'}"
                                   "; nothing was written", source=str(out_dir), field="--out")


class AtomicOutput:
    """The temporary folder of :func:`atomic_output`: write the outputs into ``tmp``;
    ``moved`` lists the files put in place once the block has ended."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.moved: list[Path] = []


@contextmanager
def atomic_output(out_dir: Path, names=()):
    """A temporary folder inside ``out_dir`` whose files are moved into ``out_dir`` all
    together when the ``with`` block ends without error, and removed otherwise.

    Whatever stops the block or the moves (an error, ``KeyboardInterrupt``,
    :class:`hatsim.signals.Interrupted`) leaves ``out_dir`` as it was: the temporary folder
    removed, the files it replaced back, and ``out_dir`` itself (and the parents made for
    it) removed if this call created it. A signal that arrives while the files are moved or
    the temporary folder is removed is held until that is done
    (:func:`hatsim.signals.held`), and then undoes the moves. ``names``, the files expected,
    are checked for replaceable targets before the block runs (every file written is checked
    again before the moves).

    Yields
    ------
    AtomicOutput
        ``.tmp``: the folder to write into (on the same file system as ``out_dir``, so a move
        is a rename); ``.moved``: after the block, the files put in place, in ``names``' order
        and then by name.
    """
    from hatsim.signals import held

    out_dir = Path(out_dir)
    _check_targets(out_dir, names)
    created = _missing_folders(out_dir)
    tmp = None
    try:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise HatsimInputError(f"cannot create output folder: {exc.strerror}",
                                   source=str(out_dir), field="--out") from None
        try:
            tmp = Path(tempfile.mkdtemp(prefix=".hatsim-", dir=out_dir))
        except OSError as exc:
            raise HatsimInputError(f"cannot write into the output folder: {exc.strerror}",
                                   source=str(out_dir), field="--out") from None
        box = AtomicOutput(tmp)
        try:
            yield box
            present = {p.name for p in tmp.iterdir()}
            written = [n for n in names if n in present]
            written += sorted(present - set(written))
            _check_targets(out_dir, written)
            with held() as got:
                done = _move_into_place(tmp, out_dir, written, undo=got)
                if not got:      # else a signal during the moves: the folder as it was
                    shutil.rmtree(tmp, ignore_errors=True)
                    tmp = None
                    box.moved = done
        except OSError as exc:
            raise HatsimInputError(f"writing the outputs failed: {exc.strerror or exc}",
                                   source=str(out_dir), field="--out") from None
    except BaseException:
        with held():
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            _remove_created(created)
        raise
    finally:
        if tmp is not None:      # only after a held signal undid the moves
            with held():
                shutil.rmtree(tmp, ignore_errors=True)
                _remove_created(created)


def write_atomically(out_dir: Path, writers: dict[str, Callable[[Path], object]],
                     on_file: Callable[[str], object] | None = None) -> list[Path]:
    """Write files into ``out_dir`` all-or-nothing (:func:`atomic_output`).

    Parameters
    ----------
    out_dir : Path
        Target folder (created if missing).
    writers : dict
        File name -> function that writes that file to the path it is given.
    on_file : callable, optional
        Called with each file's name before it is written (a progress bar's phases).

    Returns
    -------
    list of Path
        The files put in place (none if a signal arrived while they were moved).
    """
    with atomic_output(out_dir, list(writers)) as box:
        write_files(box.tmp, writers, on_file)
    return box.moved


def _move_into_place(tmp: Path, out_dir: Path, names: list[str], undo: list) -> list[Path]:
    """Move ``tmp/NAME`` to ``out_dir/NAME`` for every name, the files replaced kept in
    ``tmp/.replaced``; if a move fails, or ``undo`` is non-empty at the end (a signal
    arrived), put everything back as it was."""
    aside = tmp / ".replaced"
    aside.mkdir()
    moved: list[str] = []
    replaced: list[str] = []
    try:
        for name in names:
            target = out_dir / name
            if target.exists():
                target.replace(aside / name)
                replaced.append(name)
            (tmp / name).replace(target)
            moved.append(name)
    except BaseException:
        _put_back(out_dir, aside, moved, replaced)
        raise
    if undo:
        _put_back(out_dir, aside, moved, replaced)
    return [out_dir / name for name in moved]


def _put_back(out_dir: Path, aside: Path, moved: list[str], replaced: list[str]) -> None:
    for name in moved:
        (out_dir / name).unlink(missing_ok=True)
    for name in replaced:
        (aside / name).replace(out_dir / name)


TIMESERIES_FORMATS = {"parquet": "timeseries.parquet", "csv": "timeseries.csv"}
"""The time series' formats and their files' names."""
CSV_FLOAT_FORMAT = "%.6g"
"""How the time series' CSV writes its numbers."""


def kpis_writer(kpis: dict) -> Callable[[Path], object]:
    """The writer of ``kpis.json``."""
    return lambda p: p.write_text(dumps(kpis) + "\n")


def timeseries_writers(df, kpis: dict) -> dict[str, Callable[[Path], object]]:
    """Writers for ``timeseries.parquet``, ``timeseries.csv`` and ``kpis.json``."""
    return {
        TIMESERIES_FORMATS["parquet"]: lambda p: df.to_parquet(p, index=False),
        TIMESERIES_FORMATS["csv"]: lambda p: df.to_csv(p, index=False,
                                                      float_format=CSV_FLOAT_FORMAT),
        "kpis.json": kpis_writer(kpis),
    }


def write_files(folder: Path, writers: dict[str, Callable[[Path], object]],
                on_file: Callable[[str], object] | None = None) -> None:
    """Call each writer with ``folder / name``, ``on_file(name)`` first (a progress bar's
    phases)."""
    for name, write in writers.items():
        if on_file is not None:
            on_file(name)
        write(Path(folder) / name)


class TimeseriesFiles:
    """``timeseries.parquet`` and ``timeseries.csv`` written chunk by chunk: the same files as
    :func:`timeseries_writers` writes from a whole DataFrame (the same columns, types and
    text), with one chunk of rows in memory at a time.

    Parameters
    ----------
    parquet, csv : Path, optional
        The files to write (either may be None).
    """

    def __init__(self, parquet: Path | None = None, csv: Path | None = None):
        self.parquet_path, self.csv_path = parquet, csv
        self._parquet = None
        self._csv = None
        self.rows = 0

    def __enter__(self) -> "TimeseriesFiles":
        return self

    def write(self, records) -> None:
        """Append records (a structured array of the loop's ``OUTPUT_DTYPE``)."""
        if len(records) == 0 and self.rows:
            return
        import pandas as pd

        df = pd.DataFrame(records)
        if self.parquet_path is not None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            if self._parquet is None:
                self._parquet = pq.ParquetWriter(self.parquet_path, table.schema)
            self._parquet.write_table(table)
        if self.csv_path is not None:
            if self._csv is None:
                self._csv = open(self.csv_path, "w", newline="")
            df.to_csv(self._csv, index=False, header=self.rows == 0,
                      float_format=CSV_FLOAT_FORMAT)
        self.rows += len(df)

    def close(self) -> None:
        if self._parquet is not None:
            self._parquet.close()
            self._parquet = None
        if self._csv is not None:
            self._csv.close()
            self._csv = None

    def __exit__(self, *exc) -> None:
        self.close()


def simulate_to_files(folder: Path, truck, route, strategy="none", driver=None, options=None,
                      *, fuel=None, energy=None, output_interval=None,
                      formats=("parquet", "csv"), preview_rows: int = 20_000):
    """:func:`hatsim.simulate`, its time series written into ``folder`` as the loop makes it
    (``timeseries.parquet``, ``timeseries.csv``): memory stays bounded whatever the route's
    length. The files are written in place; for all-or-nothing, write into the folder of
    :func:`atomic_output`.

    Parameters
    ----------
    folder : Path
        An existing folder.
    truck, route, strategy, driver, options, energy
        As :func:`hatsim.simulate`.
    fuel : FuelSpec, optional
        Default reference diesel.
    output_interval : str or (kind, value), optional
        Rows every step (None, 'step'), or per time or distance ('1s', '10m':
        :func:`hatsim.timeseries.parse_interval`).
    formats : tuple of str
        Which of :data:`TIMESERIES_FORMATS` to write.
    preview_rows : int
        Most rows of the returned Result's ``df``.

    Returns
    -------
    Result
        The KPIs of every step; ``df`` the written series, or, where it has more than
        ``preview_rows`` rows, a :class:`hatsim.timeseries.Preview` of it (consecutive rows
        merged two by two, as often as needed) for figures.
    """
    import pandas as pd

    from hatsim.kpis import DIESEL
    from hatsim.sim.run import simulate_streamed
    from hatsim.timeseries import Decimator, Preview, parse_interval

    unknown = [f for f in formats if f not in TIMESERIES_FORMATS]
    if unknown:
        raise HatsimInputError(f"unknown time series format {unknown[0]!r}; allowed: "
                               f"{', '.join(TIMESERIES_FORMATS)}", field="formats")
    output_interval = parse_interval(output_interval, field="output_interval")
    folder = Path(folder)
    paths = {f: folder / TIMESERIES_FORMATS[f] for f in formats}
    rows = Decimator(output_interval)
    preview = Preview(preview_rows)
    with TimeseriesFiles(paths.get("parquet"), paths.get("csv")) as files:
        def sink(chunk):
            done = rows.feed(chunk)
            files.write(done)
            preview.feed(done)

        res = simulate_streamed(truck, route, strategy, driver, options, sink=sink,
                                fuel=fuel if fuel is not None else DIESEL, energy=energy)
        last = rows.flush()
        files.write(last)
        preview.feed(last)
    res.df = pd.DataFrame(preview.records())
    return res
