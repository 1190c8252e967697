"""hatsim against results of VECTO 3.0.1 itself, the version whose driver the vecto profile
follows (the stored .vsum is VECTO 2.2's; see test_vecto_validation.py).

VECTO 3.0.1's release notes ship the 40 t job in a zip with a 3.0.1 ``.vsum``. That job differs
from the test folder's in three documented fields (notes §0, §7.3): a secondary retarder, and
RRC 0.00555 / 0.00628 on the tractor's axles. The job is rebuilt from the test-folder files
with :func:`hatsim.io.vecto.write_job_variant`; the expected values are the 3.0.1 ``.vsum``
rows as the notes quote them (``40t_Long_Haul_Truck.v3.vsum``, Regional Delivery).
"""

from __future__ import annotations

import pytest

from hatsim.errors import HatsimInputError
from hatsim.io.vecto import read_vveh, write_job_variant

ZIP_JOB_VEHICLE = {"Retarder": {"Type": "Secondary"},
                   "AxleConfig": {"Axles": [{"RRCISO": 0.00555}, {"RRCISO": 0.00628}]}}
# VECTO 3.0.1 on the zip job, Regional Delivery (notes §7.3)
V301_FC_MAP = {"empty": 224.904, "reference": 305.383, "full": 387.645}
V301_TIME = {"empty": 1553.35, "reference": 1558.56, "full": 1577.79}
V301_REF = {"e_air_kwh": 13.680, "e_roll_kwh": 11.543, "e_aux_kwh": 2.211,
            "e_brake_kwh": 7.060, "e_retarder_kwh": 0.565, "e_transm_kwh": 3.009,
            "e_pos_ice_kwh": 40.671}


@pytest.fixture(scope="module")
def zip_runs(vecto_dir, tmp_path_factory):
    from hatsim.vecto_run import run_vecto

    job = write_job_variant(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                            tmp_path_factory.mktemp("zipjob"), vehicle=ZIP_JOB_VEHICLE)
    return {ld: run_vecto(job, vecto_dir / "cycles" / "Regional_Delivery.vdri", ld,
                          declaration_dir=vecto_dir / "declaration")[1]
            for ld in V301_FC_MAP}


def test_job_variant_changes_only_the_named_fields(vecto_dir, tmp_path):
    src = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    job = write_job_variant(src, tmp_path, vehicle=ZIP_JOB_VEHICLE)
    a, b = read_vveh(src.with_suffix(".vveh")), read_vveh(job.with_suffix(".vveh"))
    assert a.retarder_type == "None" and b.retarder_type == "Secondary"
    assert [x.rrc_iso for x in b.axles] == [0.00555, 0.00628]
    assert [x.rrc_iso for x in a.axles] == [0.0055, 0.0065]
    assert b.curb_mass_kg == a.curb_mass_kg and b.cda_m2 == a.cda_m2
    assert (tmp_path / "Retarder.vrlm").read_bytes() == (src.parent / "Retarder.vrlm").read_bytes()


@pytest.mark.parametrize("change, text", [
    ({"Retarderr": {"Type": "Secondary"}}, "no field Retarderr to change"),
    ({"AxleConfig": {"Axles": [{"RRCISO": 0.005}]}}, "AxleConfig.Axles has 2 entries"),
    ({"AxleConfig": {"Axles": []}}, "AxleConfig.Axles is a list"),
    ({"Retarder": "Secondary"}, "Retarder is an object"),
    ({"CurbWeight": "heavy"}, "CurbWeight = 'heavy' must be a number"),
])
def test_job_variant_bad_change_names_the_field(vecto_dir, tmp_path, change, text):
    src = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    with pytest.raises(HatsimInputError, match=text) as ei:
        write_job_variant(src, tmp_path, vehicle=change)
    assert "40t_Long_Haul_Truck.vveh" in str(ei.value)
    assert not any(tmp_path.iterdir())          # nothing half-written


def test_job_variant_refuses_to_overwrite_the_job(vecto_dir):
    src = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    with pytest.raises(HatsimInputError, match="another folder"):
        write_job_variant(src, src.parent, vehicle={"CurbWeight": 7000.0})


@pytest.mark.parametrize("loading", list(V301_FC_MAP))
def test_fuel_and_time_against_vecto_301(zip_runs, loading):
    k = zip_runs[loading]
    assert k["completed"]
    # measured: -0.4 / -0.8 / -0.8 % (FC), +0.9 / +0.9 / +0.6 % (time). VECTO 3.0.1 asks the
    # engine for F v2 instead of F v_mean (notes §6.2), ~1.4 % more work on this cycle
    assert k["fc_map_g_per_km"] == pytest.approx(V301_FC_MAP[loading], rel=0.03)
    assert k["time_s"] == pytest.approx(V301_TIME[loading], rel=0.02)


@pytest.mark.parametrize("key", list(V301_REF))
def test_energy_terms_against_vecto_301_reference_loading(zip_runs, key):
    k = zip_runs["reference"]
    # measured: Eair -0.1, Eroll +0.1, Eaux +0.9, Ebrake +2.7, Etransm -1.6, EposICE -0.4 %;
    # the retarder's drag -18 % (0.465 against 0.565 kWh, see docs/vecto-validation.md)
    rel = 0.20 if key == "e_retarder_kwh" else 0.05
    assert k[key] == pytest.approx(V301_REF[key], rel=rel)


def test_braking_total_against_vecto_301(zip_runs):
    # what the brakes and the retarder dissipate together: +1.2 % against 3.0.1
    k = zip_runs["reference"]
    ours = k["e_brake_kwh"] + k["e_retarder_kwh"]
    assert ours == pytest.approx(V301_REF["e_brake_kwh"] + V301_REF["e_retarder_kwh"], rel=0.05)


def test_retarder_gap_is_where_301_places_a_secondary_retarder(vecto_dir, tmp_path, zip_runs):
    # VECTO 3.0.x's PowertrainBuilder chains axle gear -> gearbox -> retarder -> clutch for a
    # 'Secondary' retarder, so there it turns at the gearbox input speed. hatsim keeps it on the
    # cardan shaft (-18 % against 3.0.1); on the gearbox input ('Primary' in hatsim) it lands
    # within 6 % (measured 0.532 against 0.565 kWh), and the brakes take up the difference
    from hatsim.vecto_run import run_vecto

    job = write_job_variant(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto", tmp_path,
                            vehicle={**ZIP_JOB_VEHICLE, "Retarder": {"Type": "Primary"}})
    k = run_vecto(job, vecto_dir / "cycles" / "Regional_Delivery.vdri", "reference",
                  declaration_dir=vecto_dir / "declaration")[1]
    sec = zip_runs["reference"]
    assert k["e_retarder_kwh"] > 1.1 * sec["e_retarder_kwh"]
    assert k["e_retarder_kwh"] == pytest.approx(V301_REF["e_retarder_kwh"], rel=0.08)
    assert (k["e_brake_kwh"] + k["e_retarder_kwh"]) == pytest.approx(
        sec["e_brake_kwh"] + sec["e_retarder_kwh"], rel=0.02)
