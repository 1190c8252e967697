"""The on-disk cache of the tables built from triangulated maps (hatsim._table_cache): the same
bytes as building them, a rebuild when a file is damaged or the inputs differ, no failure
where nothing can be written."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hatsim import _table_cache as tc
from hatsim.physics import engine as eng
from hatsim.physics import fuel_lookup as fl
from hatsim.sim import build


def _fuel(engine):
    """Fuel tables through the cache, not the in-process memo."""
    fl._tables_cached.cache_clear()
    return fl.fuel_tables(engine)


def _loss(truck):
    build._loss_tables.cache_clear()
    dlin = truck.driveline
    e = truck.engine
    tmax = max(t for _, t in e.full_load)
    dmax = max(abs(t) for _, t in e.drag)
    return build._loss_tables(dlin.model_dump_json(), e.max_speed_rpm * 1.25, tmax, dmax)


def _same(a, b):
    assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    assert not a.flags.writeable and not b.flags.writeable


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HATSIM_CACHE_DIR", str(tmp_path / "c"))
    return tmp_path / "c" / "tables"


def test_cached_fuel_tables_are_the_built_bytes(cache, monkeypatch):
    engine = eng.generic_40t_engine()
    built = fl._build_tables(engine)
    first = _fuel(engine)                        # builds and stores
    files = list(cache.glob("fuel-*.npz"))
    assert len(files) == 1
    second = _fuel(engine)                       # loads
    for name in fl.FuelTables._fields:
        _same(first._asdict()[name], second._asdict()[name])
        assert getattr(built, name).tobytes() == getattr(second, name).tobytes()
    # another engine, another file
    _fuel(eng.generic_40t_engine(aux_power_w=engine.aux_power_w + 1000.0))
    assert len(list(cache.glob("fuel-*.npz"))) == 2


def test_cached_loss_tables_are_the_built_bytes(cache, vecto_dir, monkeypatch):
    from hatsim.vecto_run import load_vecto

    job = load_vecto(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                     vecto_dir / "cycles" / "Regional_Delivery.vdri", "reference")
    assert any(g.loss_map is not None for g in job.truck.driveline.gears)
    with monkeypatch.context() as m:
        m.setenv("HATSIM_CACHE_DIR", "off")
        plain = _loss(job.truck)
    assert not cache.exists()
    stored = _loss(job.truck)
    assert len(list(cache.glob("loss-*.npz"))) == 1
    loaded = _loss(job.truck)
    for p, s, l in zip(plain, stored, loaded):
        for a, b, c in zip(p, s, l):
            _same(a, b)
            _same(a, c)


def test_a_damaged_file_is_rebuilt_and_rewritten(cache):
    engine = eng.generic_40t_engine()
    good = _fuel(engine)
    (path,) = cache.glob("fuel-*.npz")
    for damage in (b"", b"not a zip file", path.read_bytes()[:200]):
        path.write_bytes(damage)
        again = _fuel(engine)
        assert again.tri_transform.tobytes() == good.tri_transform.tobytes()
        with np.load(path) as z:                 # the good file is back
            assert z["tri_transform"].tobytes() == good.tri_transform.tobytes()


def test_a_file_with_other_arrays_is_not_taken(cache):
    built = {"a": np.arange(3.0)}
    assert tc.cached_arrays("t", "x", lambda: built, ("a",))["a"].tolist() == [0, 1, 2]
    (path,) = cache.glob("t-*.npz")
    np.savez(path, b=np.zeros(2))
    got = tc.cached_arrays("t", "x", lambda: {"a": np.arange(3.0)}, ("a",))
    assert list(got) == ["a"]


def test_inputs_code_and_versions_are_in_the_key():
    k = tc.key_of("fuel", "{}")
    assert k != tc.key_of("fuel", "{ }") and k != tc.key_of("loss", "{}")
    old = tc._DIGEST
    try:
        tc._DIGEST = "0" * 64
        assert tc.key_of("fuel", "{}") != k
    finally:
        tc._DIGEST = old
    assert tc.key_of("fuel", "{}") == k
    assert {"physics", "sim/build.py", "vehicle.py"} <= set(tc.KEY_SOURCES)


def test_nothing_writable_or_off_builds_all_the_same(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would go")
    calls = []

    def build_():
        calls.append(1)
        return {"a": np.ones(2)}

    monkeypatch.setenv("HATSIM_CACHE_DIR", str(blocker))
    assert tc.cached_arrays("t", "x", build_)["a"].tolist() == [1.0, 1.0]
    assert tc.cached_arrays("t", "x", build_)["a"].tolist() == [1.0, 1.0]
    monkeypatch.setenv("HATSIM_CACHE_DIR", "off")
    assert tc.cache_dir() is None
    tc.cached_arrays("t", "x", build_)
    assert len(calls) == 3


def test_errors_of_the_build_propagate_and_nothing_is_stored(cache):
    from hatsim.errors import HatsimInputError

    def bad():
        raise HatsimInputError("loss map cannot be triangulated", field="loss_map")

    with pytest.raises(HatsimInputError, match="cannot be triangulated"):
        tc.cached_arrays("loss", "bad", bad)
    assert not cache.exists() or not list(cache.glob("*.npz"))


def test_the_folder_keeps_at_most_max_files(cache, monkeypatch):
    monkeypatch.setattr(tc, "MAX_FILES", 3)
    for i in range(5):
        tc.cached_arrays("t", str(i), lambda: {"a": np.zeros(1)})
    assert len(list(cache.glob("*.npz"))) == 3


def test_a_warm_vecto_run_imports_no_triangulation(tmp_path, vecto_dir):
    # the second of two runs in fresh processes reads the fuel and loss tables from the
    # cache: no scipy.spatial, no threadpoolctl, the same KPIs
    job = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cycle = vecto_dir / "cycles" / "Regional_Delivery.vdri"
    code = textwrap.dedent(f"""
        import json, sys
        from hatsim.cli import main
        try:
            main(["vecto", {str(job)!r}, "--cycle", {str(cycle)!r}, "--loading", "reference",
                  "--json"])
        except SystemExit as exc:
            assert exc.code == 0, exc.code
        print("MODULES", json.dumps(sorted(m for m in sys.modules
                                           if m.startswith(("scipy.spatial", "threadpoolctl")))))
    """)
    env = dict(os.environ, HATSIM_CACHE_DIR=str(tmp_path / "c"))
    runs = []
    for _ in range(2):
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, timeout=900, check=True)
        kpis, _, modules = p.stdout.rpartition("MODULES")
        runs.append((json.loads(kpis), json.loads(modules)))
    (k1, cold), (k2, warm) = runs
    assert "scipy.spatial" in cold            # the first run triangulated the maps
    assert warm == [], warm
    assert k1 == k2
