"""VECTO readers and the declaration-mode build, checked against VECTO-3.0.1-NOTES.md."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hatsim.errors import HatsimInputError
from hatsim.io import vecto
from hatsim.io.vecto import declaration as decl
from hatsim.road import Route
from hatsim.vehicle import Truck

JOB = "40t_Long_Haul_Truck"


@pytest.fixture(scope="module")
def paths(vecto_dir):
    return dict(
        truck=vecto_dir / "40t_truck",
        job=vecto_dir / "40t_truck" / f"{JOB}.vecto",
        decl=vecto_dir / "declaration",
        cycle=vecto_dir / "cycles" / "Regional_Delivery.vdri",
        vsum=vecto_dir / "results" / f"{JOB}_Regional_Delivery.vsum",
        vmod=vecto_dir / "results" / f"{JOB}_Regional_Delivery_Reference Loading.vmod",
    )


@pytest.fixture(scope="module")
def rd_runs(paths):
    return {ld: vecto.load_vecto_job(paths["job"], paths["decl"], None, ld,
                                     cycle_path=paths["cycle"])
            for ld in ("empty", "reference", "full")}


@pytest.fixture(scope="module")
def lh_runs(paths):
    return {ld: vecto.load_vecto_job(paths["job"], paths["decl"], "LongHaul", ld)
            for ld in ("empty", "reference", "full")}


@pytest.fixture(scope="module")
def rd_ref(rd_runs):
    return rd_runs["reference"]


# ------------------------------------------------------------------------------------------
# readers on the real files
# ------------------------------------------------------------------------------------------

def test_read_vfld(paths):
    f = vecto.read_vfld(paths["truck"] / f"{JOB}.vfld")
    assert f.speed_rpm.size == 10
    assert (f.speed_rpm[0], f.full_load_nm[0], f.drag_nm[0]) == (560, 1180, -149)
    assert (f.speed_rpm[-1], f.full_load_nm[-1], f.drag_nm[-1]) == (2100, 1100, -320)
    assert f.pt1_s is not None and f.pt1_s[-1] == 0.25


def test_read_vmap(paths):
    m = vecto.read_vmap(paths["truck"] / f"{JOB}.vmap")
    assert m.speed_rpm.size == 112
    assert m.as_rows()[0] == (560.0, -149.0, 0.0)
    assert m.as_rows()[-1] == (2100.0, 1100.0, 50653.0)


@pytest.mark.parametrize("name, rows, first, last", [
    ("Axle 40t Truck.vtlm", 492, (0, -5000, 115), (2100, 35000, 565)),
    ("Indirect Gear.vtlm", 192, (0, -350, 12.06), (2100, -1000, 35.686)),
    ("Direct Gear.vtlm", 192, (0, -350, 6.81), (2100, -1000, 20.686)),
])
def test_read_vtlm(paths, name, rows, first, last):
    m = vecto.read_vtlm(paths["truck"] / name)
    assert m.input_speed_rpm.size == rows
    assert m.as_rows()[0] == pytest.approx(first)
    assert m.as_rows()[-1] == pytest.approx(last)


def test_read_vrlm(paths):
    r = vecto.read_vrlm(paths["truck"] / "Retarder.vrlm")
    assert r.speed_rpm.size == 24
    assert (r.speed_rpm[0], r.loss_torque_nm[0]) == (0, 10)
    assert r.speed_rpm[-1] == 2300


def test_read_vacc_by_position(paths):
    a = vecto.read_vacc(paths["decl"] / "VACC" / "Truck.vacc")
    np.testing.assert_allclose(a.speed_mps * 3.6, [0, 25, 50, 60, 120])
    np.testing.assert_allclose(a.a_max_mps2, [1, 1, 0.642857143, 0.5, 0.5])
    np.testing.assert_allclose(a.a_min_mps2, [-1, -1, -1, -0.5, -0.5])


def test_read_json_components(paths):
    job = vecto.read_job(paths["job"])
    assert job.vehicle_file.name == f"{JOB}.vveh"
    assert job.cycles == ("Long Haul", "Regional Delivery")
    assert [a.id for a in job.aux] == ["FAN", "STP", "AC", "ES", "PS"]
    veh = vecto.read_vveh(job.vehicle_file)
    assert (veh.category, veh.axle_configuration, veh.curb_mass_kg, veh.gvw_kg) == (
        "Tractor", "4x2", 7100, 40000)
    assert veh.cda_m2 == 6.2985 and veh.axles[1].twin_tyres and veh.axles[1].rrc_iso == 0.0065
    eng = vecto.read_veng(job.engine_file)
    assert eng.displacement_l == pytest.approx(12.73) and eng.idle_speed_rpm == 560
    gbx = vecto.read_vgbx(job.gearbox_file)
    assert gbx.axle.ratio == 2.59 and gbx.axle.loss_map_file.name == "Axle 40t Truck.vtlm"
    assert [g.ratio for g in gbx.gears] == [14.93, 11.64, 9.02, 7.04, 5.64, 4.4, 3.39, 2.65,
                                            2.05, 1.6, 1.28, 1.0]
    assert gbx.gears[-1].loss_map_file.name == "Direct Gear.vtlm"


def test_read_vsum_and_row(paths):
    df = vecto.read_vsum(paths["vsum"])
    assert len(df) == 3
    assert list(df["Loading [kg]"]) == [0, 12900, 25400]
    ref = vecto.vsum_row(df, "reference")
    assert ref["FC-Map [g/km]"] == pytest.approx(299.4737)
    assert ref["Cycle [-]"] == "Regional_Delivery.vdri"
    assert np.isnan(ref["FC-AUXc [g/h]"])                       # "-" in the file
    assert vecto.vsum_row(df, "empty")["FC-Map [g/km]"] == pytest.approx(219.7443)
    assert vecto.vsum_row(df, 25400, cycle="Regional_Delivery")["FC-Map [g/km]"] == \
        pytest.approx(378.3818)
    with pytest.raises(HatsimInputError, match="loading"):
        vecto.vsum_row(df, "half")


def test_read_vmod(paths):
    m = vecto.read_vmod(paths["vmod"])
    assert len(m) == 1571
    assert m["time [s]"].iloc[0] == 1.5 and m["Paux [kW]"].iloc[0] == pytest.approx(5.105143)
    assert m["dist [m]"].iloc[-1] == pytest.approx(25828.154, abs=1e-3)


# ------------------------------------------------------------------------------------------
# cycle -> Route
# ------------------------------------------------------------------------------------------

def test_read_vdri_regional_delivery(paths):
    c = vecto.read_cycle(paths["cycle"])
    r = c.route
    assert isinstance(r, Route) and r.name == "RegionalDelivery" and c.mission == r.name
    assert r.length_m == 25836 and r.distance_m.size == 25837
    assert [(s.distance_m, s.duration_s) for s in c.stops] == [
        (0, 2), (504, 25), (2052, 30), (9072, 30), (9252, 25), (25836, 2)]
    assert sum(s.duration_s for s in c.stops) == 114
    np.testing.assert_array_equal(np.flatnonzero(r.stop_s), [0, 504, 2052, 9072, 9252, 25836])
    assert r.grade.min() * 100 == pytest.approx(-5.2576, abs=1e-4)
    assert r.grade.max() * 100 == pytest.approx(5.5948, abs=1e-4)
    # first row s=0, v=0, stop 2 s: stand, then the next row's 45 km/h
    assert r.speed_limit_mps[0] * 3.6 == pytest.approx(45)
    assert c.stops[0].speed_after_mps * 3.6 == pytest.approx(45)
    # stop at 504 m: approach under 14.3 km/h, after the stop 37 km/h
    assert r.speed_limit_mps[503] * 3.6 == pytest.approx(14.3)
    assert r.speed_limit_mps[504] * 3.6 == pytest.approx(37)
    assert c.speed_kmh[504] == 0                          # the raw column is kept
    # last row: stop 2 s, v = 0
    assert r.speed_limit_mps[-1] == 0 and r.stop_s[-1] == 2
    # elevation as VECTO builds it (notes §1.7)
    dz = np.diff(r.elevation_m)
    np.testing.assert_allclose(dz, np.diff(r.distance_m) * c.grade_pct[:-1] / 100, atol=1e-12)
    assert r.elevation_m[0] == 0


def test_read_vdri_compress_keeps_profile(paths):
    full = vecto.read_vdri(paths["cycle"])
    small = vecto.read_vdri(paths["cycle"], compress=True)
    assert small.distance_m.size < full.distance_m.size / 5
    np.testing.assert_allclose(small.elevation_at(full.distance_m), full.elevation_m, atol=1e-9)
    i = np.searchsorted(small.distance_m, full.distance_m, side="right") - 1
    np.testing.assert_array_equal(small.speed_limit_mps[i], full.speed_limit_mps)
    assert small.stop_s.sum() == full.stop_s.sum() == 114


@pytest.mark.parametrize("name, mission", [
    ("Regional_Delivery.vdri", "RegionalDelivery"), ("Long_Haul", "LongHaul"),
    ("Urban_Delivery.vdri", "UrbanDelivery"), ("Municipal_Utility", "MunicipalUtility"),
    ("Construction.vdri", "Construction"), ("my_test cycle.vdri", "MyTestCycle"),
])
def test_mission_from_cycle_name(name, mission):
    assert vecto.mission_from_cycle_name(name) == mission


# ------------------------------------------------------------------------------------------
# declaration values (notes §1-§5)
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mission, loading, kg, mass, rrc", [
    ("LH", "empty", 0, 14600, 0.006421), ("LH", "reference", 19300, 33900, 0.005903),
    ("LH", "full", 25400, 40000, 0.005806), ("RD", "empty", 0, 14600, 0.006407),
    ("RD", "reference", 12900, 27500, 0.006014), ("RD", "full", 25400, 40000, 0.005793),
])
def test_masses_and_rrc(rd_runs, lh_runs, mission, loading, kg, mass, rrc):
    j = (lh_runs if mission == "LH" else rd_runs)[loading]
    assert j.loading_kg == kg and j.total_mass_kg == mass
    assert j.truck.mass_kg == mass
    assert j.truck.tractor.mass_kg == 7100
    assert j.truck.trailer.mass_kg == 7500 + kg and j.truck.trailer.payload_kg == kg
    assert j.rrc_total == pytest.approx(rrc, abs=5e-7)
    t = j.truck
    s = j.group_load_shares
    total = s[0] * t.tyres_front.rr_a + s[1] * t.tyres_drive.rr_a + s[2] * t.tyres_trailer.rr_a
    assert total == pytest.approx(j.rrc_total, rel=1e-12)
    assert t.tyres_front.rr_b == t.tyres_drive.rr_b == t.tyres_trailer.rr_b == 0


def test_segment_axle_shares(rd_ref, lh_runs):
    assert rd_ref.hdv_class == "5"
    assert rd_ref.axle_load_shares == pytest.approx((0.25, 0.25, 1 / 6, 1 / 6, 1 / 6))
    assert lh_runs["full"].group_load_shares == pytest.approx((0.20, 0.25, 0.55))


def test_uniform_rrc_option(paths, rd_ref):
    j = vecto.load_vecto_job(paths["job"], paths["decl"], "RegionalDelivery",
                             rrc_per_axle=False)
    t = j.truck
    assert t.tyres_front.rr_a == t.tyres_drive.rr_a == t.tyres_trailer.rr_a == j.rrc_total
    assert j.rrc_total == rd_ref.rrc_total and j.loading == "reference"


def test_wheels_radius_reduced_mass(rd_ref):
    t = rd_ref.truck
    assert rd_ref.dynamic_radius_m == pytest.approx(0.4882675, abs=1e-7)
    assert (t.tyres_front.wheels, t.tyres_drive.wheels, t.tyres_trailer.wheels) == (2, 4, 6)
    assert (t.tyres_front.wheel_inertia_kgm2, t.tyres_drive.wheel_inertia_kgm2,
            t.tyres_trailer.wheel_inertia_kgm2) == (14.9, 14.9, 19.2)
    assert rd_ref.reduced_wheel_mass_kg == pytest.approx(858.2, abs=0.05)
    assert t.wheel_reduced_mass_kg == pytest.approx(858.2, abs=0.05)
    assert t.tyres_trailer.rolling_radius_m == pytest.approx(0.4882675, abs=1e-7)


def test_crosswind_cda(rd_ref):
    tab = dict((round(v * 3.6), c) for v, c in rd_ref.cda_table)
    expected = {0: 7.9552, 60: 7.9552, 65: 7.7829, 70: 7.6342, 75: 7.5057, 80: 7.3945,
                85: 7.2978, 90: 7.2134, 95: 7.1393, 100: 7.0740}
    assert set(tab) == set(expected)
    for k, v in expected.items():
        assert tab[k] == pytest.approx(v, abs=6e-5), k
    assert rd_ref.truck.aero.cda_table == rd_ref.cda_table
    assert rd_ref.truck.aero.air_density_kg_m3 == 1.188 == rd_ref.air_density


def test_aux_power(rd_ref, lh_runs):
    assert rd_ref.aux_power_w == pytest.approx(5105.14, abs=0.01)
    assert rd_ref.truck.engine.aux_power_w == rd_ref.aux_power_w
    assert rd_ref.aux_breakdown_w == pytest.approx(
        {"FAN": 1200, "STP": 378, "AC": 200, "ES": 1507.142857, "PS": 1820})
    lh = lh_runs["reference"]
    assert lh.aux_power_w == pytest.approx(4893.43, abs=0.01)
    assert lh.aux_breakdown_w == pytest.approx(
        {"FAN": 1000, "STP": 432, "AC": 350, "ES": 1771.428571, "PS": 1340})


def test_whtc(rd_ref, lh_runs):
    assert rd_ref.whtc_factor == pytest.approx(1.0025, abs=1e-9)
    assert lh_runs["reference"].whtc_factor == pytest.approx(1.0145, abs=1e-9)
    assert rd_ref.whtc_factor_as_released == pytest.approx(0.9999, abs=1e-9)
    assert lh_runs["reference"].whtc_factor_as_released == pytest.approx(0.9999, abs=1e-9)
    assert rd_ref.whtc_weights == pytest.approx({"Urban": 0.17, "Rural": 0.30, "Motorway": 0.53})
    e = rd_ref.truck.engine
    assert (e.whtc_urban, e.whtc_rural, e.whtc_motorway) == (0.97, 0.99, 1.02)


def test_engine(rd_ref):
    e = rd_ref.truck.engine
    assert rd_ref.engine_inertia_kgm2 == pytest.approx(5.1471, abs=1e-9)
    assert e.inertia_kgm2 == pytest.approx(5.1471, abs=1e-9)
    assert e.idle_speed_rpm == 560 and e.max_speed_rpm == 2100
    assert e.full_load[3] == (1000, 2300) and e.drag[-1] == (2100, -320)
    assert len(e.fuel_map) == 112
    assert rd_ref.engine_characteristics.rated_speed_rpm == pytest.approx(1736.5, abs=0.05)
    assert rd_ref.engine_characteristics.max_power_w == pytest.approx(350.5e3, abs=50)
    assert rd_ref.engine_characteristics.max_torque_nm == 2300
    assert rd_ref.engine_characteristics.n95h_rpm == pytest.approx(1857.5, abs=0.05)
    assert rd_ref.engine_characteristics.n_lo_rpm == pytest.approx(900.0, abs=0.05)
    assert rd_ref.engine_characteristics.n_pref_rpm == pytest.approx(1248.0, abs=0.05)
    assert rd_ref.engine_characteristics.emergency_upshift_rpm == pytest.approx(1971.8, abs=0.05)
    assert rd_ref.engine_characteristics.clutch_slip_speed_rpm == pytest.approx(595.3, abs=0.05)
    np.testing.assert_allclose(rd_ref.engine_characteristics.shift_down,
                               [(560, 0), (560, 811.1), (1074.0, 2300)], atol=0.05)
    np.testing.assert_allclose(rd_ref.engine_characteristics.shift_up,
                               [(1248.0, 0), (1248.0, 1219.6), (1857.5, 2300)], atol=0.05)
    assert rd_ref.pt1_table[1] == (800, 0.47)


def test_driveline_and_rest(rd_ref):
    t = rd_ref.truck
    assert isinstance(t, Truck) and t.eaxle.enabled is False
    d = t.driveline
    assert [g.ratio for g in d.gears][:2] == [14.93, 11.64] and len(d.gears) == 12
    assert d.gears[0].loss_map[0] == (0, -350, 12.06)
    assert d.gears[-1].loss_map[0] == (0, -350, 6.81)
    assert d.axle_ratio == 2.59 and len(d.axle_loss_map) == 492
    assert d.shift_interruption_s == 1.0 and d.min_shift_interval_s == 4.0
    assert d.torque_reserve == 0.2
    assert t.gravity_mps2 == 9.81
    assert rd_ref.fuel_density_kg_per_l == 0.832 and rd_ref.co2_per_kg_fuel == 3.16
    assert rd_ref.retarder is None
    np.testing.assert_allclose(rd_ref.accel_table.speed_mps * 3.6, [0, 25, 50, 60, 120])
    assert rd_ref.route is not None and rd_ref.route.length_m == 25836
    assert rd_ref.vsum_key == vecto.VsumKey(f"{JOB}.vecto", "Regional_Delivery.vdri", 14600,
                                            12900, "reference")


def test_vsum_key_finds_row(paths, rd_runs):
    df = vecto.read_vsum(paths["vsum"])
    for ld, j in rd_runs.items():
        row = vecto.vsum_row(df, ld, cycle=j.vsum_key.cycle)
        assert row["Loading [kg]"] == j.vsum_key.loading_kg
        assert row["Mass [kg]"] == j.vsum_key.mass_kg


def test_custom_loading_and_runs(paths):
    j = vecto.load_vecto_job(paths["job"], paths["decl"], "Regional Delivery", loading_kg=5000)
    assert j.loading == "custom" and j.total_mass_kg == 19600
    runs = vecto.load_vecto_runs(paths["job"], paths["decl"])
    assert [(r.mission, r.loading) for r in runs] == [
        (m, ld) for m in ("LongHaul", "RegionalDelivery") for ld in ("empty", "reference", "full")]


def test_declaration_helpers():
    assert decl.canonical_mission("rd") == "RegionalDelivery"
    assert decl.canonical_mission("Long haul") == "LongHaul"
    assert decl.canonical_mission("Moon") is None


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------

@pytest.fixture
def truck_copy(paths, tmp_path):
    dst = tmp_path / "truck"
    shutil.copytree(paths["truck"], dst)
    return dst


def _edit_json(path, fn):
    doc = json.loads(path.read_text(encoding="utf-8-sig"))
    fn(doc)
    path.write_text(json.dumps(doc), encoding="utf-8-sig")


@pytest.mark.parametrize("name, what", [(f"{JOB}.vfld", "FullLoadCurve"),
                                        (f"{JOB}.vveh", "VehicleFile"),
                                        ("Indirect Gear.vtlm", "Gears[1].LossMap")])
def test_missing_referenced_file(paths, truck_copy, name, what):
    (truck_copy / name).unlink()
    job = truck_copy / f"{JOB}.vecto"
    with pytest.raises(HatsimInputError) as e:
        vecto.load_vecto_job(job, paths["decl"], "RegionalDelivery", "reference")
    msg = str(e.value)
    assert str(job) in msg and name in msg and what in msg and "not found" in msg


def test_unknown_file_version(paths, truck_copy):
    veh = truck_copy / f"{JOB}.vveh"
    _edit_json(veh, lambda d: d["Header"].update(FileVersion=99))
    with pytest.raises(HatsimInputError, match="FileVersion = 99") as e:
        vecto.load_vecto_job(truck_copy / f"{JOB}.vecto", paths["decl"], "RD")
    assert str(veh) in str(e.value)
    with pytest.raises(HatsimInputError, match="FileVersion") as e:
        vecto.read_vveh(veh)
    assert e.value.source == str(veh)


def test_missing_json_field(truck_copy):
    eng = truck_copy / f"{JOB}.veng"
    _edit_json(eng, lambda d: d["Body"].pop("IdlingSpeed"))
    with pytest.raises(HatsimInputError, match="IdlingSpeed") as e:
        vecto.read_veng(eng)
    assert e.value.source == str(eng)


def test_non_numeric_cell(paths, truck_copy):
    p = truck_copy / f"{JOB}.vmap"
    lines = p.read_text(encoding="utf-8-sig").splitlines()
    lines[3] = "560,abc,5295"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8-sig")
    with pytest.raises(HatsimInputError) as e:
        vecto.read_vmap(p)
    msg = str(e.value)
    assert str(p) in msg and "line 4" in msg and "torque" in msg and "'abc'" in msg
    with pytest.raises(HatsimInputError, match="line 4"):
        vecto.load_vecto_job(truck_copy / f"{JOB}.vecto", paths["decl"], "RD")


def test_unknown_mission_and_bad_loading(paths):
    with pytest.raises(HatsimInputError, match="UrbanDelivery.*allowed: LongHaul, "
                                               "RegionalDelivery") as e:
        vecto.load_vecto_job(paths["job"], paths["decl"], "UrbanDelivery", "reference")
    assert str(paths["job"]) in str(e.value)
    with pytest.raises(HatsimInputError, match="loading 'half'") as e:
        vecto.load_vecto_job(paths["job"], paths["decl"], "RegionalDelivery", "half")
    assert str(paths["job"]) in str(e.value)
    with pytest.raises(HatsimInputError, match="loading_kg"):
        vecto.load_vecto_job(paths["job"], paths["decl"], "RD", loading_kg=30000)
    with pytest.raises(HatsimInputError, match="not both"):
        vecto.load_vecto_job(paths["job"], paths["decl"], "RD", "full", loading_kg=1000)
    with pytest.raises(HatsimInputError, match="mission"):
        vecto.load_vecto_job(paths["job"], paths["decl"])


def test_bad_aux_technology(paths, truck_copy):
    job = truck_copy / f"{JOB}.vecto"
    _edit_json(job, lambda d: d["Body"]["Aux"][0].update(Technology="Jet engine"))
    with pytest.raises(HatsimInputError, match="FAN.*Jet engine") as e:
        vecto.load_vecto_job(job, paths["decl"], "RD")
    assert str(job) in str(e.value)


def test_missing_declaration_table(paths, tmp_path):
    d = tmp_path / "decl"
    shutil.copytree(paths["decl"], d)
    (d / "Wheels.csv").unlink()
    with pytest.raises(HatsimInputError, match="Wheels.csv"):
        vecto.load_vecto_job(paths["job"], d, "RD")


@pytest.mark.parametrize("text, match", [
    ("<s>,<v>,<grad>\n0,0,0\n1,10,0\n", "<stop>"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n1,x,0,0\n", "line 3, column <v>: 'x'"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n5,10,0,0\n5,10,0,0\n", "line 4, column <s>"),
    ("<t>,<v>\n0,0\n1,10\n", "time-based"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n5,0,0,0\n9,10,0,0\n", "line 3: target speed 0"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n5,10,40,0\n", r"line 3, column <grad>: 40 % is outside"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n5,500,0,0\n", r"500 km/h is outside .*\[0, 150\]"),
    ("<s>,<v>,<grad>,<stop>\n0,0.1,0,0\n5,0.1,0,0\n", "0 \\(a stop\\) or at least 1 km/h"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n5,0,0,1\n", "never moves"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,1e9\n5,10,0,0\n", r"1e\+09 s is outside"),
])
def test_vdri_errors(tmp_path, text, match):
    p = tmp_path / "Bad_Cycle.vdri"
    p.write_text(text)
    with pytest.raises(HatsimInputError, match=match) as e:
        vecto.read_vdri(p)
    assert str(p) in str(e.value)


def test_vsum_missing_column(tmp_path):
    p = tmp_path / "x.vsum"
    p.write_text("Job [-],Cycle [-],Loading [kg]\n1,a.vdri,0\n", encoding="utf-8-sig")
    with pytest.raises(HatsimInputError, match="missing column") as e:
        vecto.read_vsum(p)
    assert str(p) in str(e.value)


def test_csv_too_few_columns(tmp_path):
    p = tmp_path / "x.vtlm"
    p.write_text("a,b,c\n" + "0,1\n" * 4)
    with pytest.raises(HatsimInputError, match="line 2: 2 columns"):
        vecto.read_vtlm(p)


# ------------------------------------------------------------------------------------------
# the VECTO CSV rules: one reader for the component files, the cycles, tables and results
# ------------------------------------------------------------------------------------------

CYCLE_HEADER = "<s>,<v>,<grad>,<stop>"
CYCLE_ROWS = ["0,0,0,2", "10,50,0,0", "20,50,1.5,0", "30,0,0,2"]
VTLM_HEADER = "Input Speed [rpm],Input Torque [Nm],Torque Loss [Nm]"
VTLM_ROWS = [f"{n},{t},{abs(t) / 20 + 3:g}" for n in (0, 1000, 2000) for t in (-100, 0, 100)]
CSV_FILES = {"cycle": ("Cycle.vdri", CYCLE_HEADER, CYCLE_ROWS, vecto.read_cycle),
             "component": ("Gear.vtlm", VTLM_HEADER, VTLM_ROWS, vecto.read_vtlm)}


def _write_csv(tmp_path, kind, lines, encoding="utf-8"):
    name = CSV_FILES[kind][0]
    p = tmp_path / name
    p.write_bytes("\n".join(lines).encode(encoding) + b"\n")
    return p, CSV_FILES[kind][3]


@pytest.mark.parametrize("kind", CSV_FILES)
def test_csv_row_with_more_cells_than_the_header_is_refused(tmp_path, kind):
    _, header, rows, _ = CSV_FILES[kind]
    width = header.count(",") + 1
    p, read = _write_csv(tmp_path, kind, [header, rows[0], rows[1] + ",7", *rows[2:]])
    with pytest.raises(HatsimInputError, match=rf"line 3: {width + 1} values for the header's "
                                               rf"{width} columns") as e:
        read(p)
    assert str(p) in str(e.value)
    # empty cells at the end of a row (a trailing comma) are not values
    p, read = _write_csv(tmp_path, kind, [header, rows[0] + ",,", *(r + "," for r in rows[1:])])
    read(p)


@pytest.mark.parametrize("kind", CSV_FILES)
def test_csv_header_of_numbers_is_refused(tmp_path, kind):
    _, header, rows, _ = CSV_FILES[kind]
    p, read = _write_csv(tmp_path, kind, ["# lost its header", *rows])
    with pytest.raises(HatsimInputError, match=rf"line 2: the header line '{rows[0]}' is all "
                                               "numbers: the file has no header line") as e:
        read(p)
    assert str(p) in str(e.value) and e.value.field == "header"


@pytest.mark.parametrize("kind", CSV_FILES)
@pytest.mark.parametrize("cell", ["abc", "nan", "inf", "", "TRUE", "1 5", "1,5"])
def test_csv_cell_that_is_no_finite_number_is_refused(tmp_path, kind, cell):
    _, header, rows, _ = CSV_FILES[kind]
    bad = rows[2].split(",")
    bad[1] = cell
    p, read = _write_csv(tmp_path, kind, [header, *rows[:2], ",".join(bad), *rows[3:]])
    if cell == "1,5":                      # a decimal comma: one value too many
        match = "line 4: .* values for the header's"
    else:
        column = "<v>" if kind == "cycle" else r"2 \(input torque \[Nm\]\)"
        match = rf"line 4, column {column}: '{cell}' is not a finite number"
    with pytest.raises(HatsimInputError, match=match) as e:
        read(p)
    assert str(p) in str(e.value)


@pytest.mark.parametrize("kind", CSV_FILES)
@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig"])
def test_csv_comments_blank_lines_and_line_numbers(tmp_path, kind, encoding):
    _, header, rows, read = CSV_FILES[kind]
    plain = read(_write_csv(tmp_path, kind, [header, *rows])[0])
    lines = ["# comment, with, commas", "", header, "   # indented comment", rows[0], "",
             ",,", *rows[1:3], "\t", *rows[3:]]
    p, read = _write_csv(tmp_path, kind, lines, encoding)
    got = read(p)
    for a, b in ((plain.distance_m, got.distance_m), (plain.speed_kmh, got.speed_kmh)) \
            if kind == "cycle" else ((plain.loss_torque_nm, got.loss_torque_nm),):
        np.testing.assert_array_equal(a, b)
    bad = rows[2].split(",")
    bad[0] = "x"
    lines[lines.index(rows[2])] = ",".join(bad)
    p, read = _write_csv(tmp_path, kind, [line.replace(",", " , ") for line in lines], encoding)
    with pytest.raises(HatsimInputError, match=r"line 9, column .*: 'x' is not a finite"):
        read(p)


def test_csv_numbers_are_read_as_float_reads_them(tmp_path):
    rng = np.random.default_rng(7)
    texts = [f"{x:.17g}" for x in rng.uniform(-1, 1, 200) * 10.0 ** rng.integers(-8, 8, 200)]
    texts += ["1.02453667268308E-02", "0.1", "+.5", "5.", "1_0", "\u0663.\u0665"]
    rows = [f"{n},{t},3" for n, t in zip(range(len(texts)), texts)]
    p, read = _write_csv(tmp_path, "component", [VTLM_HEADER, *rows])
    m = read(p)
    assert m.input_torque_nm.tobytes() == np.array([float(t) for t in texts]).tobytes()


def test_csv_numbers_in_decimal_notation_are_read_as_float_reads_them(tmp_path):
    # the plain-number path (numpy.loadtxt), columns asked in another order than the file's
    rng = np.random.default_rng(11)
    xs = rng.uniform(-1, 1, 300) * 10.0 ** rng.integers(-12, 12, 300)
    texts = [f"{x:.17g}" for x in xs] + [f"{x:.6E}" for x in xs] + ["+.5", "5.", "-0", "1e3"]
    rows = [f"{t},{n},{3 * n}" for n, t in enumerate(texts)]
    p = tmp_path / "plain.csv"
    p.write_text("a,b,c\n" + "\n".join(rows) + "\n")
    got = vecto.read_vecto_csv(p).floats([2, 0], ["c", "a"])
    want = np.array([[float(3 * n), float(t)] for n, t in enumerate(texts)])
    assert got.tobytes() == want.tobytes()


def test_csv_rows_too_short(tmp_path):
    p, read = _write_csv(tmp_path, "cycle", [CYCLE_HEADER, "0,0,0,2", "10,50,0", "30,0,0,2"])
    with pytest.raises(HatsimInputError, match=r"line 3: 3 columns, expected at least 4 "
                                               r"\(<s>, <v>, <grad>, <stop>\)"):
        read(p)


def test_csv_cells_are_the_stripped_text_and_empty_past_a_short_row(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("a , b,c\n 1 ,x y,\t3\n4,5\n\n6 ,7, 8 \n")
    t = vecto.read_vecto_csv(p)
    assert t.header == ("a", "b", "c") and t.line_numbers.tolist() == [2, 3, 5]
    assert t.cells().tolist() == [["1", "x y", "3"], ["4", "5", ""], ["6", "7", "8"]]
    assert t.cells([2, 0]).tolist() == [["3", "1"], ["", "4"], ["8", "6"]]
    assert t.row_cells() == [["1", "x y", "3"], ["4", "5"], ["6", "7", "8"]]
    np.testing.assert_array_equal(t.floats([0], ["a"])[:, 0], [1, 4, 6])
    with pytest.raises(HatsimInputError, match=r"line 3: 2 columns, expected at least 3"):
        t.floats([2, 0], ["c", "a"])


def test_header_of_numbers_in_a_job_file(paths, truck_copy):
    fld = truck_copy / f"{JOB}.vfld"
    _edit_rows(lambda L: L[1:])(fld)
    with pytest.raises(HatsimInputError, match=r"vfld: line 1: the header line '560,1180,-149,"
                                               r"0.6' is all numbers.*\(engine speed \[rpm\]"):
        vecto.load_vecto_job(truck_copy / f"{JOB}.vecto", paths["decl"], "RD", "reference")


def test_declaration_table_row_with_more_cells(paths, tmp_path):
    d = tmp_path / "decl"
    shutil.copytree(paths["decl"], d)
    pt1 = d / "PT1.csv"
    lines = pt1.read_text(encoding="utf-8-sig").splitlines()
    lines[2] += ",0.5"
    pt1.write_text("\n".join(lines) + "\n", encoding="utf-8-sig")
    with pytest.raises(HatsimInputError, match=r"PT1.csv: line 3: 3 values for the header's 2 "):
        vecto.load_vecto_job(paths["job"], d, "RD")


def test_vsum_row_with_too_few_values(tmp_path):
    p = tmp_path / "x.vsum"
    p.write_text("Job [-],Cycle [-],distance [km],FC-Map [g/km],Mass [kg],Loading [kg]\n"
                 "1,a.vdri,25.8,300,14600,0\n1,a.vdri,25.8,300\n", encoding="utf-8-sig")
    with pytest.raises(HatsimInputError, match="line 3: 4 values for 6 columns"):
        vecto.read_vsum(p)
    p.write_text("Job [-],Cycle [-],distance [km],FC-Map [g/km],Mass [kg],Loading [kg]\n"
                 "1,a.vdri,25.8,3OO,14600,0\n", encoding="utf-8-sig")
    with pytest.raises(HatsimInputError, match=r"line 2, column 'FC-Map \[g/km\]': '3OO' is "
                                               "not a number"):
        vecto.read_vsum(p)


def test_secondary_retarder_is_simulated(paths, truck_copy):
    from hatsim.vecto_run import run_vecto

    veh = truck_copy / f"{JOB}.vveh"
    _edit_json(veh, lambda d: d["Body"]["Retarder"].update(Type="Secondary", Ratio=2.0))
    job = vecto.load_vecto_job(truck_copy / f"{JOB}.vecto", paths["decl"], "RD", "reference")
    r = job.truck.driveline.retarder
    vrlm = vecto.read_vrlm(truck_copy / "Retarder.vrlm")
    assert r.position == "secondary" and r.ratio == 1.0        # 3.0.1 ignores the ratio
    assert job.retarder.ratio == 2.0                            # but it is read
    np.testing.assert_allclose(np.asarray(r.loss), np.column_stack([vrlm.speed_rpm,
                                                                    vrlm.loss_torque_nm]))
    _, k_ret, _ = run_vecto(truck_copy / f"{JOB}.vecto", paths["cycle"], "reference",
                            declaration_dir=paths["decl"])
    _, k0, _ = run_vecto(paths["job"], paths["cycle"], "reference",
                         declaration_dir=paths["decl"])
    # 10-20 N m of drag on the cardan shaft over the trip: about half a kWh (VECTO 3.0.1 on
    # the zip job of the notes §7.3, also a secondary retarder: 0.565 kWh)
    assert k0["e_retarder_kwh"] == 0.0
    assert 0.3 < k_ret["e_retarder_kwh"] < 0.8
    assert k_ret["fc_map_g_per_km"] > k0["fc_map_g_per_km"]


def test_mission_from_cycle_name_and_its_error(paths, tmp_path):
    for name, mission in (("LongHaul.vdri", "LongHaul"), ("Long_Haul.vdri", "LongHaul"),
                          ("Regional_Delivery.vdri", "RegionalDelivery"),
                          ("RegionalDelivery.vdri", "RegionalDelivery")):
        assert decl.mission_from_cycle_name(name) == mission
    cyc = tmp_path / "MyCycle.vdri"
    cyc.write_text("<s>,<v>,<grad>,<stop>\n0,0,0,2\n1,50,0,0\n500,50,0,0\n501,0,0,2\n")
    with pytest.raises(HatsimInputError, match="MyCycle.vdri.*--mission") as e:
        vecto.load_vecto_job(paths["job"], paths["decl"], None, "reference", cycle_path=cyc)
    assert str(paths["job"]) in str(e.value)
    job = vecto.load_vecto_job(paths["job"], paths["decl"], "LongHaul", "reference",
                               cycle_path=cyc)
    assert job.mission == "LongHaul" and job.loading_kg == pytest.approx(19300.0)


def _axle(k, key, value):
    return lambda d: d["Body"]["AxleConfig"]["Axles"][k].update({key: value})


def _edit_rows(fn):
    def edit(path):
        lines = path.read_text(encoding="utf-8-sig").splitlines()
        path.write_text("\n".join(fn(lines)) + "\n", encoding="utf-8")
    return edit


@pytest.mark.parametrize("name, edit, match", [
    (f"{JOB}.vveh", _axle(1, "FzISO", 0), r"Axles\[1\]\.FzISO = 0 is outside .*\(0, 200000\] N"),
    (f"{JOB}.vveh", _axle(1, "FzISO", -31300), r"FzISO = -31300 is outside"),
    (f"{JOB}.vveh", _axle(0, "RRCISO", -0.0065), r"Axles\[0\]\.RRCISO = -0.0065 is outside"),
    (f"{JOB}.vveh", lambda d: d["Body"].update(CdA=-6.3), r"CdA = -6.3 is outside .*m\^2"),
    (f"{JOB}.vveh", lambda d: d["Body"].update(CurbWeight="heavy"), "CurbWeight = 'heavy'"),
    (f"{JOB}.vveh", lambda d: d["Body"]["AxleConfig"].update(Type="6x2"),
     r"AxleConfig.Type '6x2' has 3 axles in VECTO's segment table \(class 10\), "
     "AxleConfig.Axles lists 2"),
    (f"{JOB}.vgbx", lambda d: d["Body"].update(TracInt="x"), "TracInt = 'x' is not a finite"),
    (f"{JOB}.vgbx", lambda d: d["Body"].update(TqReserve=None), "TqReserve = None"),
    (f"{JOB}.vgbx", lambda d: d["Body"]["Gears"][3].update(Ratio=-9.02),
     r"Gears\[3\]\.Ratio = -9.02 is outside the allowed range \(0, 100\]"),
    (f"{JOB}.vgbx", lambda d: d["Body"].update(TorqueConverter={"Enabled": "false"}),
     r"TorqueConverter\.Enabled = 'false' has the wrong type \(expected bool\)"),
    (f"{JOB}.vecto", lambda d: d["Body"].update(SavedInDeclMode="false"),
     "SavedInDeclMode = 'false' has the wrong type"),
    (f"{JOB}.vecto", lambda d: d["Body"].update(EngineOnlyMode="false"), "EngineOnlyMode"),
    (f"{JOB}.vfld", _edit_rows(lambda L: L[:3]), r"starts at 560 rpm .* above 55% .*n_lo"),
    (f"{JOB}.vfld", _edit_rows(lambda L: [L[0]] + [",".join([r.split(",")[0], "0"]
                                                             + r.split(",")[2:]) for r in L[1:]]),
     "nowhere positive"),
    (f"{JOB}.vfld", _edit_rows(lambda L: [L[0]] + [r.replace(".", ",") for r in L[1:]]),
     r"line 2: 5 values for the header's 4 columns \(a decimal comma\?\)"),
    (f"{JOB}.vfld", _edit_rows(lambda L: [L[0]] + [",".join(r.split(",")[:2] + ["149"]
                                                             + r.split(",")[3:]) for r in L[1:]]),
     r"line 2, column drag torque \[Nm\]: 149 is positive"),
    (f"{JOB}.vmap", _edit_rows(lambda L: L[:2] + [L[1]] + L[2:]),
     r"line 3: the point \(engine speed \[rpm\] .*\) is given twice \(also line 2\)"),
    (f"{JOB}.vmap", _edit_rows(lambda L: [L[0]] + [f"{600 + 10 * i},{100 * i},{1000 + i}"
                                                    for i in range(6)]), "all points lie on one"),
    (f"{JOB}.vmap", _edit_rows(lambda L: [L[0]] + [r for r in L[1:]
                                                    if float(r.split(",")[0]) >= 1200]),
     "the fuel map covers 1200-2100 rpm; it must cover the engine's range from idle 560 rpm"),
    ("Indirect Gear.vtlm", _edit_rows(lambda L: [L[0]] + ["1000,0,5"] * 5), "given twice"),
    ("Indirect Gear.vtlm", _edit_rows(lambda L: [L[0]] + [",".join(r.split(",")[:2] + ["5000"])
                                                          for r in L[1:]]),
     r"line 2, column torque loss \[Nm\]: 5000 N m is more than the largest input torque"),
])
def test_component_values_are_checked(paths, truck_copy, name, edit, match):
    p = truck_copy / name
    (_edit_json(p, edit) if p.suffix in (".vveh", ".vgbx", ".vecto") else edit(p))
    job = truck_copy / f"{JOB}.vecto"
    with pytest.raises(HatsimInputError, match=match) as e:
        vecto.load_vecto_job(job, paths["decl"], "RD", "reference")
    assert str(p) in str(e.value) and len(str(e.value).splitlines()) == 1


def test_retarder_loss_must_not_be_negative(paths, truck_copy):
    _edit_json(truck_copy / f"{JOB}.vveh", lambda d: d["Body"]["Retarder"].update(
        Type="Secondary", File="Retarder.vrlm"))
    _edit_rows(lambda L: [L[0]] + [r.split(",")[0] + ",-1" for r in L[1:]])(
        truck_copy / "Retarder.vrlm")
    with pytest.raises(HatsimInputError, match=r"Retarder\.vrlm: line 2, column loss torque "
                                               r"\[Nm\]: -1 is negative"):
        vecto.load_vecto_job(truck_copy / f"{JOB}.vecto", paths["decl"], "RD", "reference")


def test_unreadable_file_is_an_input_error(paths, truck_copy, monkeypatch):
    # (chmod 000 does not stop root, who runs CI: the OS error is raised directly)
    fld = truck_copy / f"{JOB}.vfld"
    real = Path.read_bytes

    def read_bytes(self):
        if self == fld:
            raise PermissionError(13, "Permission denied")
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    with pytest.raises(HatsimInputError, match="cannot read the file: Permission denied") as e:
        vecto.load_vecto_job(truck_copy / f"{JOB}.vecto", paths["decl"], "RD", "reference")
    assert str(fld) in str(e.value)


def test_curb_mass_against_gvw(paths, truck_copy):
    veh = truck_copy / f"{JOB}.vveh"
    job = truck_copy / f"{JOB}.vecto"
    _edit_json(veh, lambda d: d["Body"].update(CurbWeight=33000))
    with pytest.raises(HatsimInputError, match=r"CurbWeight 33000 kg \+ the standard trailer "
                                               r"7500 kg is above MassMax 40 t") as e:
        vecto.load_vecto_job(job, paths["decl"], "RD", "reference")
    assert str(veh) in str(e.value)
    # a heavy tractor: the reference loading is capped at the full one, and the run says so
    _edit_json(veh, lambda d: d["Body"].update(CurbWeight=30000))
    j = vecto.load_vecto_job(job, paths["decl"], "RD", "reference")
    assert j.loading_kg == 2500.0
    assert len(j.notes) == 1 and "reference loading 12900 kg is above the full" in j.notes[0]
    assert vecto.load_vecto_job(paths["job"], paths["decl"], "RD", "reference").notes == ()


def test_ignored_file_fields_pointing_at_no_file_are_noted(paths, truck_copy):
    job = truck_copy / f"{JOB}.vecto"
    kw = dict(declaration_dir=paths["decl"], loading="reference", cycle_path=paths["cycle"])
    assert vecto.load_vecto_job(job, **kw).notes == ()       # the reference job: all exist

    def edit(doc):
        doc["Body"]["VACC"] = "gone.vacc"
        doc["Body"]["Aux"][0]["Path"] = "fan.vaux"
    _edit_json(job, edit)
    _edit_json(truck_copy / f"{JOB}.vveh", lambda d: d["Body"].update(CdCorrFile="cd.vcdv"))
    (truck_copy / "Retarder.vrlm").unlink()                 # Retarder.Type None: ignored
    notes = vecto.load_vecto_job(job, **kw).notes
    assert len(notes) == 4
    assert any(n.startswith(f"{JOB}.vecto: VACC = ") and "gone.vacc" in n and
               "points at a file that does not exist" in n for n in notes)
    assert any("Aux[0].Path" in n for n in notes) and any("CdCorrFile" in n for n in notes)
    assert any(f"{JOB}.vveh: Retarder.File" in n for n in notes)
