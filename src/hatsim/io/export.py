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


def write_atomically(out_dir: Path, writers: dict[str, Callable[[Path], object]],
                     on_file: Callable[[str], object] | None = None) -> list[Path]:
    """Write files into ``out_dir`` all-or-nothing.

    Every file is written into a hidden temporary folder inside ``out_dir`` (on the same file
    system, so that a move is a rename) and moved into place only when all of them are
    written; a file it replaces is kept aside until every move is done. Whatever stops the
    writing (an error, ``KeyboardInterrupt``, :class:`hatsim.signals.Interrupted`) leaves
    ``out_dir`` as it was: the temporary folder removed, the files it replaced back, and
    ``out_dir`` itself (and the parents made for it) removed if this call created it. A
    signal that arrives while the files are moved or the temporary folder is removed is
    held until that is done (:func:`hatsim.signals.held`), and then undoes the moves.

    Parameters
    ----------
    out_dir : Path
        Target folder (created if missing).
    writers : dict
        File name -> function that writes that file to the path it is given.
    on_file : callable, optional
        Called with each file's name before it is written (a progress bar's phases).
    """
    from hatsim.signals import held

    out_dir = Path(out_dir)
    for name in writers:             # nothing is written if a target cannot be replaced
        target = out_dir / name
        if target.is_dir() or (target.exists() and not os.access(target, os.W_OK)):
            raise HatsimInputError(f"{name} is {'a folder' if target.is_dir() else 'read-only'}"
                                   "; nothing was written", source=str(out_dir), field="--out")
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
        try:
            for name, write in writers.items():
                if on_file is not None:
                    on_file(name)
                write(tmp / name)
            with held() as got:
                done = _move_into_place(tmp, out_dir, list(writers), undo=got)
                if got:          # a signal during the moves: the folder as it was
                    return []
                shutil.rmtree(tmp, ignore_errors=True)
                tmp = None
            return done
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


def timeseries_writers(df, kpis: dict) -> dict[str, Callable[[Path], object]]:
    """Writers for ``timeseries.parquet``, ``timeseries.csv`` and ``kpis.json``."""
    return {
        "timeseries.parquet": lambda p: df.to_parquet(p, index=False),
        "timeseries.csv": lambda p: df.to_csv(p, index=False, float_format="%.6g"),
        "kpis.json": lambda p: p.write_text(dumps(kpis) + "\n"),
    }
