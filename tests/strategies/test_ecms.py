"""ECMS: its search finds the least equivalent consumption J as well as a scan of the e-axle's
range does, and never settles on a force the engine cannot follow where one it can exists."""

from __future__ import annotations

import numpy as np
import pytest

from hatsim import preset, simulate
from hatsim.params import Driver
from hatsim.sim.components.brakes import RET_NONE, retarder_step
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.sim.tables import scratch_row, unpack
from hatsim.strategies import ECMS, StrategyData, decision
from hatsim.strategies.ecms import E_V_MIN, equivalent_rate, step_constants

SCAN = 41          # forces of the scan over the e-axle's range
ROWS = 20000       # steps recorded at most
_ecms = ECMS.decide


@decision
def ecms_scanned(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """ECMS's force; beside it, in the plan's rows from the second on: J at that force and
    the least J of a scan of the e-axle's range (and of F3 = 0); the count of rows in the
    first row's last column (its first ones are ECMS's scratch)."""
    f = _ecms(step, state, params, fbuf, ibuf, index, sdata, mem, plan)
    if step.mode != MODE_DRIVE or step.speed_mid_mps < sdata[E_V_MIN]:
        return f
    last = plan.shape[1] - 1
    n = int(plan[0, last])
    if n >= ROWS:
        return f
    tb = unpack(fbuf, ibuf, index)
    gb = tb.gearbox
    t_ret = scratch_row(plan, gb.ratios.size + 1)
    t_ret[:] = 0.0
    if params.brakes.retarder != RET_NONE:
        retarder_step(params, step.speed_mid_mps / params.axles.radius2_m
                      * params.gearbox.axle_ratio, gb.ratios, tb.brakes.retarder_speed_radps,
                      tb.brakes.retarder_torque_nm, t_ret)
    c = step_constants(params, tb, step, state, sdata, t_ret)
    a = step.f3_min_n
    b = step.f3_max_n
    best = np.inf
    for i in range(SCAN + 1):
        x = 0.0 if i == SCAN else a + (b - a) * i / (SCAN - 1)
        j, _ = equivalent_rate(tb, c, x, -1)
        best = min(best, j)
    j_f, _ = equivalent_rate(tb, c, min(max(f, a), b), -1)
    plan[n + 1, 0] = j_f
    plan[n + 1, 1] = best
    plan[0, last] = n + 1
    return f


class ScannedECMS(ECMS):
    name = "ecms_scanned"
    decide = ecms_scanned

    def setup(self, ctx):
        d = super().setup(ctx)
        self.rows = np.zeros((ROWS + 1, d.plan.shape[1] + 1))
        return StrategyData(sdata=d.sdata, mem=d.mem, plan=self.rows)


def test_ecms_finds_the_least_equivalent_consumption(vecto_dir):
    from hatsim.io.vecto import read_vdri

    route = read_vdri(vecto_dir / "cycles" / "Regional_Delivery.vdri")
    strat = ScannedECMS()
    res = simulate(preset("eu-40t-etrailer"), route, strat, Driver(cruise_speed_mps=80 / 3.6))
    assert res.kpis["completed"]
    n = int(strat.rows[0, -1])
    j_f, j_scan = strat.rows[1:n + 1, 0], strat.rows[1:n + 1, 1]
    assert n > 2500                  # decisions scanned (about 3,000 with adaptive steps)
    penalty = 100.0        # g/s: J beyond the engine's full load is 1e3 g/s per N m lacking
    # never a force the engine cannot follow where the scan finds one it can (the search
    # over the whole range did, 32 times on this cycle, at starts and on climbs)
    assert not np.any((j_f > penalty) & (j_scan < penalty))
    # where no force lets the engine follow, the one nearest to it (the largest)
    stuck = j_scan >= penalty
    assert np.all(j_f[stuck] <= j_scan[stuck] + 1e-9 * j_scan[stuck])
    # elsewhere as low as the scan's least J, but for the golden section's last narrowing
    gap = (j_f - j_scan)[~stuck]
    assert gap.mean() < 0.01                      # g/s, against a mean J of about 6 g/s
    assert np.percentile(gap, 99) < 0.2
