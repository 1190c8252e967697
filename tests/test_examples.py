"""The scenarios of examples/ load and run as they are; the committed mountain pass is what
its script writes."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from hatsim.cli import main
from hatsim.io.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
TOMLS = sorted((ROOT / "examples").glob("*.toml"))
SWEEPS = [p for p in TOMLS if "vary" in tomllib.loads(p.read_text())]
EXAMPLES = [p for p in TOMLS if p not in SWEEPS]


def _skip_if_input_absent(sc: Path) -> None:
    route = tomllib.loads(sc.read_text()).get("route", {})
    if "path" in route and not (sc.parent / route["path"]).is_file():
        pytest.skip(f"{sc.name}: its route {route['path']} is absent "
                    "(the shared VECTO data beside the repository)")


@pytest.mark.parametrize("sc", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_loads(sc):
    _skip_if_input_absent(sc)
    s = load_scenario(sc)
    assert s.route.length_m > 1000 and s.name


@pytest.mark.parametrize("sw", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_every_example_sweep_resolves(sw):
    from hatsim.sweeps import load_sweep

    base = tomllib.loads(sw.read_text())["scenario"]
    _skip_if_input_absent(sw.parent / base)
    s = load_sweep(sw)
    assert s.points and set(s.keys) == set(tomllib.loads(sw.read_text())["vary"])


def test_the_gpx_example_runs_over_the_pass(tmp_path, capsys):
    with pytest.raises(SystemExit) as ei:
        main(["run", str(ROOT / "examples" / "mountain_pass_gpx.toml"), "--out", str(tmp_path),
              "--json", "--no-figure"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    assert k["completed"] and k["distance_km"] == pytest.approx(33.07, abs=0.01)


def test_the_committed_mountain_pass_is_what_the_script_writes(tmp_path):
    # the script is seeded; a numpy whose random Generator draws another stream would fail
    # this: then regenerate the files and docs/routes.md's table (make_mountain_pass --check)
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_mountain_pass.py"), "--dir",
                    str(tmp_path)], check=True, capture_output=True)
    for name in ("mountain_pass.gpx", "mountain_pass.csv"):
        assert (tmp_path / name).read_bytes() == (ROOT / "examples" / "routes" / name).read_bytes()
