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


def _imported_by(args: list[str], full: bool = False, timeout: float = 300) -> set[str]:
    """The top-level packages (``full``: all modules) a fresh interpreter has loaded after
    `hatsim ARGS`."""
    name = "m" if full else "m.split('.')[0]"
    code = ("import sys\nfrom hatsim.cli import main\ntry:\n    main(%r)\nexcept SystemExit:\n"
            "    pass\nprint(' '.join(sorted({%s for m in sys.modules})))" % (args, name))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=timeout, check=True)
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


def test_vecto_without_out_imports_no_data_frame_or_plotting_library(vecto_dir):
    """`hatsim vecto` without --out prints KPIs only: it reads the VECTO files with numpy
    and runs the KPI-only simulation, so pandas (and pyarrow behind it) and matplotlib stay
    unloaded; numba (the compiled loop) is expected."""
    job = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cycle = vecto_dir / "cycles" / "Regional_Delivery.vdri"
    for extra in ([], ["--json"]):
        mods = _imported_by(["vecto", str(job), "--cycle", str(cycle), "--loading",
                             "reference", *extra], timeout=900)
        assert "numba" in mods                   # it did simulate
        assert not mods & {"pandas", "matplotlib", "pyarrow"}, mods


def test_the_program_loads_the_compiler_without_scipy_linalg(vecto_dir, tmp_path):
    """As the program, `hatsim vecto` answers numba's BLAS probe without importing
    scipy.linalg (cli._compiler_without_blas_probe), and scipy.linalg stays importable
    afterwards; called with argv in a caller's process, main() leaves numba's probe alone.
    (The first run fills the table cache, triangulating the fuel map with scipy.spatial,
    which imports scipy.linalg; the second run reads the cache.)"""
    import os

    env = dict(os.environ, HATSIM_CACHE_DIR=str(tmp_path / "cache"))
    job = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cycle = vecto_dir / "cycles" / "Regional_Delivery.vdri"
    code = ("import atexit, sys\nfrom hatsim.cli import main\n"
            "def after():\n"
            "    before = 'scipy.linalg' in sys.modules\n"
            "    import numba.np.arraymath as am, scipy.linalg.cython_blas\n"
            "    print(before, am._HAVE_BLAS, flush=True)\n"
            "atexit.register(after)\n"
            "sys.argv = ['hatsim'] + sys.argv[1:]\nmain()")
    for _ in range(2):
        p = subprocess.run([sys.executable, "-c", code, "vecto", str(job), "--cycle",
                            str(cycle)], capture_output=True, text=True, timeout=900, env=env)
        assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[-1] == "False False"
    code_argv = ("import sys\nfrom hatsim.cli import main\ntry:\n    main(%r)\n"
                 "except SystemExit:\n    pass\nimport numba.np.arraymath as am\n"
                 "print(am._HAVE_BLAS)" % (["vecto", str(job), "--cycle", str(cycle)],))
    p = subprocess.run([sys.executable, "-c", code_argv], capture_output=True, text=True,
                       timeout=900, check=True)
    assert p.stdout.splitlines()[-1] == "True"


def test_hatsim_calls_no_function_that_numbas_blas_probe_chooses_for():
    """numba's BLAS probe (numba.np.arraymath) chooses only how np.convolve and
    np.correlate are compiled; hatsim's sources call neither, so the program may answer it
    "no" (cli._compiler_without_blas_probe) and every kernel compiles as it would with it."""
    import re
    from pathlib import Path

    import hatsim

    root = Path(hatsim.__file__).parent
    sources = sorted(root.rglob("*.py"))
    assert len(sources) > 40, sources                # the walk found the package
    pattern = re.compile(r"\b(np|numpy)\.(convolve|correlate)\s*\(")
    for path in sources:
        text = path.read_text(encoding="utf-8")
        assert not pattern.search(text), path


def test_vecto_refuses_a_bad_cycle_before_loading_the_simulator(vecto_dir, tmp_path):
    cycle = tmp_path / "Regional_Delivery.vdri"
    cycle.write_text("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,5x0,0,0\n20,0,0,2\n")
    code = ("import sys\nfrom hatsim.cli import main\ntry:\n    main(%r)\n"
            "except SystemExit as e:\n    print(e.code)\n"
            "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))"
            % (["vecto", str(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"),
                "--cycle", str(cycle)],))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300, check=True)
    status, mods = p.stdout.splitlines()[-2:]
    assert status == "2"
    assert p.stderr == (f"hatsim: error: {cycle}: line 3, column <v>: '5x0' is not a finite "
                        "number\n")
    assert not set(mods.split()) & {"numba", "llvmlite", "scipy", "pandas"}


def test_the_program_refuses_a_bad_cycle_without_loading_the_compiler(vecto_dir, tmp_path):
    """As the program too (where numba's registries are loaded just before simulating,
    cli._compiler_without_blas_probe), a bad cycle is refused before numba is imported."""
    cycle = tmp_path / "Regional_Delivery.vdri"
    cycle.write_text("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,5x0,0,0\n20,0,0,2\n")
    code = ("import atexit, sys\nfrom hatsim.cli import main\n"
            "atexit.register(lambda: print('numba' in sys.modules, flush=True))\n"
            "sys.argv = ['hatsim'] + sys.argv[1:]\nmain()")
    p = subprocess.run([sys.executable, "-c", code, "vecto",
                        str(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"),
                        "--cycle", str(cycle)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2
    assert p.stdout.splitlines()[-1] == "False"


def test_reading_vecto_files_imports_no_data_frame_library(vecto_dir):
    code = ("import sys\nfrom hatsim.io.vecto import read_cycle, read_vmap\n"
            f"read_cycle({str(vecto_dir / 'cycles' / 'Regional_Delivery.vdri')!r})\n"
            f"read_vmap({str(vecto_dir / '40t_truck' / '40t_Long_Haul_Truck.vmap')!r})\n"
            "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300, check=True)
    mods = set(p.stdout.split())
    assert not mods & {"pandas", "pyarrow", "matplotlib", "numba", "scipy"}, mods


def test_the_program_ends_at_once_with_its_output_status_and_atexit_functions(tmp_path):
    """As the program, main() ends the process without the interpreter's teardown
    (cli._exit_at_once), with the output flushed, the exit status kept and the atexit
    functions run; called with argv it raises SystemExit as before."""
    code = ("import atexit, sys\nfrom hatsim.cli import main\n"
            "atexit.register(lambda: print('atexit ran', file=sys.stderr))\n"
            "sys.argv = ['hatsim'] + sys.argv[1:]\nmain()\nprint('not reached')")
    ok = subprocess.run([sys.executable, "-c", code, "presets", "--json"],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0 and "not reached" not in ok.stdout
    assert set(json.loads(ok.stdout)) == {"cob2021", "generic_40t", "eu-40t-etrailer"}
    assert ok.stderr == "atexit ran\n"
    bad = subprocess.run([sys.executable, "-c", code, "vecto", str(tmp_path / "no.vecto"),
                          "--cycle", str(tmp_path / "no.vdri")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.splitlines() == [f"hatsim: error: {tmp_path / 'no.vecto'}: job file "
                                       "not found", "atexit ran"]
    with pytest.raises(SystemExit) as ei:
        main(["presets"])
    assert ei.value.code == 0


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
        elif (section in ("driver", "options", "energy", "output") and line.startswith("# ")
              and " = " in line and "..." not in line and not line.startswith("#  ")):
            out.append(line[2:])
    path = tmp_path / "all.toml"
    path.write_text("\n".join(out) + "\n")
    data = tomllib.loads(path.read_text())
    assert set(data["options"]) == set(SimOptions.model_fields)
    sc = hatsim.load_scenario(path)
    assert (sc.driver, sc.options, sc.energy) == (Driver(), SimOptions(), EnergyOptions())
    assert data["output"] == {"interval": "step"} and sc.output_interval is None


def test_template_reads_the_field_docstrings_itself():
    """The models leave their field docstrings to the template (pydantic's
    use_attribute_docstrings would parse every class's source on import): it finds them,
    a class's own over its bases', and an explicit description first."""
    from pydantic import Field

    from hatsim.io.template import attribute_docs, model_lines
    from hatsim.vehicle import Model, Tyres

    assert Tyres.model_fields["slip"].description is None
    assert attribute_docs(Tyres)["slip"].startswith("Constant longitudinal slip e of Eq. 12")
    assert "rr_a" not in attribute_docs(Tyres)         # no docstring below it

    class Base(Model):
        a: float = 1.0
        """base a"""
        b: float = 2.0
        """base b"""

    class Child(Base):
        b: float = 3.0
        """child b"""
        c: float = Field(4.0, description="explicit c")
        """docstring c"""

    assert attribute_docs(Child) == {"a": "base a", "b": "child b", "c": "docstring c"}
    text = "\n".join(model_lines(Child, "child"))
    for doc in ("base a", "child b", "explicit c"):
        assert doc in text
    assert "docstring c" not in text


def test_scenario_without_template_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["scenario"])
    assert ei.value.code == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
