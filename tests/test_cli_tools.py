"""`hatsim presets`, `hatsim scenario --template`, `hatsim.load_scenario`, and what the
quick commands import."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from hatsim.cli import main

HEAVY = ("pandas", "matplotlib", "numba", "llvmlite", "scipy", "pyarrow")


def _imported_by(args: list[str], full: bool = False) -> set[str]:
    """The top-level packages (``full``: all modules) a fresh interpreter has loaded after
    `hatsim ARGS`."""
    name = "m" if full else "m.split('.')[0]"
    code = ("import sys\nfrom hatsim.cli import main\ntry:\n    main(%r)\nexcept SystemExit:\n"
            "    pass\nprint(' '.join(sorted({%s for m in sys.modules})))" % (args, name))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300, check=True)
    return set(p.stdout.splitlines()[-1].split())


def test_help_imports_no_numerical_library():
    mods = _imported_by(["--help"])
    assert not mods & {*HEAVY, "numpy", "pydantic"}, mods & {*HEAVY, "numpy", "pydantic"}


def test_presets_imports_no_data_frame_plotting_or_compiler():
    mods = _imported_by(["presets"])
    assert not mods & set(HEAVY), mods & set(HEAVY)
    # nor the triangulation's helpers: the ratings need no map read
    assert "threadpoolctl" not in mods
    full = _imported_by(["presets"], full=True)
    unneeded = {"hatsim.physics.driveline", "hatsim.physics.fuel_lookup", "hatsim.sim",
                "hatsim.strategies", "hatsim.io.export"}
    assert not full & unneeded, full & unneeded


def test_presets_lists_every_preset_with_its_ratings(capsys):
    from hatsim.vehicle import PRESETS

    with pytest.raises(SystemExit) as ei:
        main(["presets", "--json"])
    assert ei.value.code == 0
    table = json.loads(capsys.readouterr().out)
    assert list(table) == list(PRESETS)
    et = table["eu-40t-etrailer"]
    assert et["mass_kg"] == 40000.0 and et["battery_kwh"] == 200.0
    assert (et["eaxle_peak_power_kw"], et["eaxle_continuous_power_kw"]) == (350.0, 210.0)
    assert table["generic_40t"]["battery_kwh"] is None
    assert 349 < table["cob2021"]["engine_peak_power_kw"] < 351
    with pytest.raises(SystemExit):
        main(["presets"])
    text = capsys.readouterr().out.splitlines()
    assert text[0].split()[0] == "preset" and len(text) == 1 + len(PRESETS)
    assert "200 kWh NMC 700 V" in text[-1] and "350/210" in text[-1]


def _template(capsys) -> str:
    with pytest.raises(SystemExit) as ei:
        main(["scenario", "--template"])
    assert ei.value.code == 0
    return capsys.readouterr().out


def test_template_has_every_field_and_runs_as_it_is(capsys, tmp_path):
    from hatsim.params import Driver, EnergyOptions, SimOptions
    from hatsim.vehicle import Battery, EAxle, Engine, Motor, Truck

    text = _template(capsys)
    for model in (Truck, Driver, SimOptions, EnergyOptions, Engine, EAxle, Motor, Battery):
        for name in model.model_fields:
            # a field, or a sub-model's table ([truck.tractor])
            assert f"# {name} = " in text or f".{name}]" in text, (model.__name__, name)
    assert "allowed [0.001, 2]" in text          # SimOptions.dt_max_s's range
    assert tomllib.loads(text)["truck"] == {"preset": "generic_40t"}
    path = tmp_path / "t.toml"
    path.write_text(text)
    import hatsim

    sc = hatsim.load_scenario(path)
    assert sc.truck == hatsim.preset("generic_40t") and sc.inputs == (path.resolve(),)


def test_template_defaults_are_the_models(capsys, tmp_path):
    """Uncommenting every `key = value` line of [driver], [options] and [energy] gives the
    models' defaults (the template's values are the models' own)."""
    import hatsim
    from hatsim.params import Driver, EnergyOptions, SimOptions

    out, section = [], None
    for line in _template(capsys).splitlines():
        if line.startswith("["):
            section = line.strip("[]")
            out.append(line)
        elif (section in ("driver", "options", "energy") and line.startswith("# ")
              and " = " in line and "..." not in line and not line.startswith("#  ")):
            out.append(line[2:])
    path = tmp_path / "all.toml"
    path.write_text("\n".join(out) + "\n")
    data = tomllib.loads(path.read_text())
    assert set(data["options"]) == set(SimOptions.model_fields)
    sc = hatsim.load_scenario(path)
    assert (sc.driver, sc.options, sc.energy) == (Driver(), SimOptions(), EnergyOptions())


def test_scenario_without_template_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["scenario"])
    assert ei.value.code == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
