"""The caches of hatsim.sim.build: what a sweep's points share is built once, and a changed
input never gets a stale block (the packed inputs equal those built with the caches empty)."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from hatsim.params import Driver, SimOptions
from hatsim.road import Route, paper_profile
from hatsim.sim import build
from hatsim.vehicle import preset, with_overrides


def _clear():
    build._ROAD_CACHE.clear()
    build._engine_driveline_cached.cache_clear()


def _cold(*args, **kw):
    """loop_inputs with every cache of build emptied first (what it gives uncached)."""
    _clear()
    li = build.loop_inputs(*args, **kw)
    _clear()
    return li


def _same(a, b) -> bool:
    return (a.params.tobytes() == b.params.tobytes() and np.array_equal(a.fbuf, b.fbuf)
            and np.array_equal(a.ibuf, b.ibuf) and np.array_equal(a.index, b.index))


@pytest.fixture
def truck():
    return preset("eu-40t-etrailer")


def test_changed_inputs_are_not_served_from_the_cache(truck):
    route, driver, options = paper_profile(), Driver(), SimOptions()
    first = build.loop_inputs(truck, route, driver, options)
    assert _same(first, _cold(truck, route, driver, options))
    build.loop_inputs(truck, route, driver, options)          # warm: every block cached
    changed = [
        (truck, route, driver.model_copy(update={"cruise_speed_mps": 70 / 3.6}), options),
        (truck, route, Driver(overspeed_mps=0.2), options),
        (truck, route, Driver(accel_table=[(0, 0.5, -0.5), (30, 0.3, -0.6)]), options),
        (truck, paper_profile(grade_limit=0.02), driver, options),
        (truck, paper_profile(speed_limit_mps=60 / 3.6), driver, options),
        (with_overrides(truck, {"engine": {"max_speed_rpm": 2400}}), route, driver, options),
        (with_overrides(truck, {"engine": {"aux_power_w": 3000}}), route, driver, options),
        (with_overrides(truck, {"driveline": {"axle_ratio": 3.1}}), route, driver, options),
        (with_overrides(truck, {"driveline": {"shift_interruption_s": 0.5}}), route, driver,
         options),
        (with_overrides(truck, {"battery": {"capacity_kwh": 350}}), route, driver, options),
        (with_overrides(truck, {"eaxle": {"motor": {"continuous_power_w": 150e3}}}), route,
         driver, options),
        (with_overrides(truck, {"tyres_drive": {"rolling_radius_m": 0.52}}), route, driver,
         options),
        (truck, route, driver, SimOptions(driveline_losses="paper")),
        (truck, route, driver, SimOptions(rotating_inertia=False)),
        (truck, route, driver, SimOptions(shift_check_interval_s=0.3)),
    ]
    for args in changed:
        got = build.loop_inputs(*args)
        assert not _same(got, first), args[1:]          # each change changes the inputs ...
        assert _same(got, _cold(*args)), args[1:]       # ... as an uncached build does
        build.loop_inputs(*args)
        assert _same(build.loop_inputs(*args), got)     # and served again, the same
    assert _same(build.loop_inputs(truck, route, driver, options), first)


def test_a_route_is_keyed_by_its_object_and_never_by_an_address_reused():
    driver, options, truck = Driver(), SimOptions(), preset("generic_40t")
    s = np.arange(0.0, 3001.0, 10.0)
    results = []
    for k in range(6):
        # a new route each time, dropped at once: CPython may give the next one the same
        # address; the grade differs each time, so a hit on a stale entry would show
        r = Route(s, s * 0.002 * k)
        results.append((k, build.loop_inputs(truck, r, driver, options).fbuf.copy()))
        del r
        gc.collect()
    for (k, a), (j, b) in zip(results, results[1:]):
        assert not np.array_equal(a, b), (k, j)
    for k, a in results:
        assert np.array_equal(a, _cold(truck, Route(s, s * 0.002 * k), driver, options).fbuf)


def test_a_route_made_writeable_is_not_cached():
    r = paper_profile()
    driver, options, truck = Driver(), SimOptions(), preset("generic_40t")
    assert build.route_token(r) is not None
    assert build.route_token(r) == build.route_token(r)
    assert build.route_token(paper_profile()) != build.route_token(r)
    before = build.loop_inputs(truck, r, driver, options)
    r.elevation_m.setflags(write=True)       # a caller who insists on editing a route
    r.elevation_m[5:] += 1.0
    assert build.route_token(r) is None
    assert build.loop_inputs(truck, r, driver, options).fbuf.tobytes() != before.fbuf.tobytes()


def test_cached_blocks_are_read_only_and_the_caller_owns_the_dicts(truck):
    route, driver, options = paper_profile(), Driver(), SimOptions()
    params, tabs = build._powertrain_groups(truck, options)
    road, drv, _ = build._road_and_driver(route, driver, build.top_speed_mps(truck))
    for group in ("engine", "gearbox", "brakes"):
        for name, a in tabs[group].items():
            assert not a.flags.writeable, (group, name)
    for group in (road, drv):
        for name, a in group.items():
            assert not a.flags.writeable, name
    # a caller that edits the dicts it got does not edit the next caller's
    tabs["engine"].clear()
    params["engine"]["aux_power_w"] = -1.0
    road.clear()
    params2, tabs2 = build._powertrain_groups(truck, options)
    road2, _, _ = build._road_and_driver(route, driver, build.top_speed_mps(truck))
    assert tabs2["engine"] and road2 and params2["engine"]["aux_power_w"] >= 0.0
