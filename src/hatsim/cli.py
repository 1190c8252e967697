"""Command line: a thin layer over the Python API.

Every bad input ends as one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Optional

import typer

from hatsim.errors import HatsimInputError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  help="hatsim: hybrid articulated heavy-truck simulator.")


@app.callback()
def _root() -> None:
    """hatsim: hybrid articulated heavy-truck simulator."""


def _fail(exc: Exception) -> None:
    typer.echo(f"hatsim: error: {exc}", err=True)
    raise typer.Exit(code=2)


@app.command()
def paper(
    out: Path = typer.Option(Path("out/paper"), "--out", help="Folder for figure and CSV."),
    json_out: bool = typer.Option(False, "--json", help="Print the KPIs as one JSON object."),
    preset: str = typer.Option("cob2021", help="Truck preset."),
    speed_kmh: float = typer.Option(80.0, help="Constant speed [km/h]."),
    grade_limit: float = typer.Option(0.03, help="Steepest grade of the hill [-]."),
    ramp_length_m: float = typer.Option(math.pi * 1000.0, help="Length of hill and downhill [m]."),
    flat_m: float = typer.Option(2000.0, help="Length of each flat stretch [m]."),
    no_files: bool = typer.Option(False, "--no-files", help="Write no figure or CSV."),
):
    """Reproduce the seed paper: Fig. 4 and its table (constant-speed model, Eqs. 1-22)."""
    from hatsim.paper import reproduce

    try:
        res = reproduce(preset_name=preset, speed_kmh=speed_kmh, grade_limit=grade_limit,
                        ramp_length_m=ramp_length_m, flat_lengths_m=(flat_m,) * 3,
                        out_dir=None if no_files else out)
    except HatsimInputError as exc:
        _fail(exc)
    from hatsim.io.export import dumps

    if json_out:
        typer.echo(dumps(res.kpis))
    else:
        from hatsim.paper import table

        typer.echo(table(res.kpis))
        if not no_files:
            typer.echo(f"\nwrote {out / 'paper_fig4.png'} and {out / 'paper_series.csv'}")


def main(argv: Optional[list[str]] = None) -> None:
    """Console entry point."""
    try:
        app(args=argv, standalone_mode=True)
    except HatsimInputError as exc:  # pragma: no cover - commands catch their own
        typer.echo(f"hatsim: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
