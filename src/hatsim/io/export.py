"""Writers at the edge: time series (Parquet/CSV), KPIs (JSON), all-or-nothing.

Outputs are first written into a temporary folder beside the target and moved into place only
when every file has been written, so a failure never leaves a half-written output.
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


def write_atomically(out_dir: Path, writers: dict[str, Callable[[Path], object]]) -> list[Path]:
    """Write files into ``out_dir`` all-or-nothing.

    Parameters
    ----------
    out_dir : Path
        Target folder (created if missing).
    writers : dict
        File name -> function that writes that file to the path it is given.
    """
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HatsimInputError(f"cannot create output folder: {exc.strerror}",
                               source=str(out_dir), field="--out") from None
    for name in writers:             # nothing is written if a target cannot be replaced
        target = out_dir / name
        if target.is_dir() or (target.exists() and not os.access(target, os.W_OK)):
            raise HatsimInputError(f"{name} is {'a folder' if target.is_dir() else 'read-only'}"
                                   "; nothing was written", source=str(out_dir), field="--out")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=".hatsim-", dir=out_dir))
    except OSError as exc:
        raise HatsimInputError(f"cannot write into the output folder: {exc.strerror}",
                               source=str(out_dir), field="--out") from None
    try:
        for name, write in writers.items():
            write(tmp / name)
        done = []
        for name in writers:
            target = out_dir / name
            (tmp / name).replace(target)
            done.append(target)
        return done
    except OSError as exc:
        raise HatsimInputError(f"writing the outputs failed: {exc.strerror or exc}",
                               source=str(out_dir), field="--out") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def timeseries_writers(df, kpis: dict) -> dict[str, Callable[[Path], object]]:
    """Writers for ``timeseries.parquet``, ``timeseries.csv`` and ``kpis.json``."""
    return {
        "timeseries.parquet": lambda p: df.to_parquet(p, index=False),
        "timeseries.csv": lambda p: df.to_csv(p, index=False, float_format="%.6g"),
        "kpis.json": lambda p: p.write_text(dumps(kpis) + "\n"),
    }
