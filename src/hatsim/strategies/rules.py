"""Load-following rules with an SOC window: the kind of strategy a hybrid's controller runs
when it knows the tractor's power demand but not the road ahead.

In the driver's drive mode:

- **assist** where the power the motion asks for at the wheels exceeds a threshold (a share
  of the engine's rated power, so the engine is spared its least efficient, highest loads),
  with the excess, while the SOC is above its low mark (tapering to nothing at it);
- **regenerate downhill**, where the motion asks for a negative force (the truck would need
  braking to hold its target): the e-axle takes it before the engine's drag;
- **recharge gently** while the SOC is below its target band: a small charging power, which
  the engine then supplies at a higher, more efficient load (load-point shifting).

Braking and coasting ahead of lower targets regenerate through the blended braking of the
loop (:mod:`hatsim.sim.solve`).
"""

from __future__ import annotations

import numpy as np

from hatsim.errors import HatsimInputError, is_number
from hatsim.physics.gearshift import engine_characteristics
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.strategies.base import Strategy, StrategyData, decision, register

# positions in sdata
(R_P_ASSIST_W, R_ASSIST_SHARE, R_SOC_LOW, R_SOC_TARGET, R_SOC_BAND, R_P_CHARGE_W,
 R_REGEN_DOWNHILL, R_V_MIN) = range(8)


@decision
def rules_decide(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """The e-axle's force by the rules (see the module docstring) [N]."""
    if step.mode != MODE_DRIVE:
        return 0.0
    v = step.speed_mid_mps
    if v < sdata[R_V_MIN]:
        return 0.0
    soc = state.battery.soc
    f_dem = step.demand_force_n
    if f_dem < 0.0:
        return f_dem if sdata[R_REGEN_DOWNHILL] > 0 else 0.0
    p_dem = f_dem * v
    f = 0.0
    if p_dem > sdata[R_P_ASSIST_W]:
        taper = (soc - sdata[R_SOC_LOW]) / max(sdata[R_SOC_TARGET] - sdata[R_SOC_LOW], 1e-6)
        taper = min(max(taper, 0.0), 1.0)
        f = sdata[R_ASSIST_SHARE] * (p_dem - sdata[R_P_ASSIST_W]) / v * taper
    if f <= 0.0 and soc < sdata[R_SOC_TARGET] - sdata[R_SOC_BAND]:
        f = -sdata[R_P_CHARGE_W] / v
    return f


def _share(value, name, lo=0.0, hi=1.0, lo_open=False):
    if not is_number(value) or not (lo < value if lo_open else lo <= value) or value > hi:
        left = "(" if lo_open else "["
        raise HatsimInputError(f"{name} = {value!r} is outside the allowed range "
                               f"{left}{lo:g}, {hi:g}]", field=name)
    return float(value)


@register
class Rules(Strategy):
    """Load-following assist with an SOC window (see :mod:`hatsim.strategies.rules`).

    Parameters
    ----------
    assist_above : float
        The threshold as a share of the engine's rated power [-] (default 0.6: above ~60 %
        of its rating a diesel runs richer and hotter, its BSFC rises off its best island).
    assist_share : float
        Share of the demand above the threshold the motor takes [-].
    soc_low : float, optional
        SOC below which the motor no longer assists (default: 20 % of the window above its
        bottom); it must lie in the battery's window [soc_min, soc_max], checked at set-up,
        where the truck is known [-].
    soc_band : float
        Half-width of the band around the target (the start SOC) below which it recharges [-].
    charge_power_kw : float
        Charging power while below the band [kW] (default 20: about 6 % of the engine's
        rating, enough to refill 1 % of a 200 kWh pack in 6 minutes without moving the
        engine far from its load).
    regen_downhill : bool
        Take negative demands (downhill) with the e-axle.
    """

    name = "rules"
    decide = rules_decide

    def __init__(self, assist_above: float = 0.6, assist_share: float = 1.0,
                 soc_low: float | None = None, soc_band: float = 0.02,
                 charge_power_kw: float = 20.0, regen_downhill: bool = True):
        self.assist_above = _share(assist_above, "assist_above", 0.0, 1.0, lo_open=True)
        self.assist_share = _share(assist_share, "assist_share")
        self.soc_low = None if soc_low is None else _share(soc_low, "soc_low")
        self.soc_band = _share(soc_band, "soc_band", 0.0, 0.5)
        if not is_number(charge_power_kw) or not 0 <= charge_power_kw <= 500:
            raise HatsimInputError(f"charge_power_kw = {charge_power_kw!r} is outside the "
                                   "allowed range [0, 500] kW", field="charge_power_kw")
        self.charge_power_kw = float(charge_power_kw)
        if not isinstance(regen_downhill, bool):
            raise HatsimInputError(f"regen_downhill = {regen_downhill!r} must be true or "
                                   "false", field="regen_downhill")
        self.regen_downhill = regen_downhill

    def setup(self, ctx):
        from hatsim.sim.build import engine_of

        eng = engine_of(ctx.truck)
        fl = np.asarray(eng.full_load, float)
        p_rated = engine_characteristics(fl[:, 0], fl[:, 1], eng.idle_speed_rpm).max_power_w
        b = ctx.truck.battery
        soc_min, soc_max = (b.soc_min, b.soc_max) if b is not None else (0.0, 1.0)
        if self.soc_low is not None and not soc_min <= self.soc_low <= soc_max:
            raise HatsimInputError(f"strategy 'rules': soc_low = {self.soc_low!r} is outside "
                                   f"the battery's SOC window (battery.soc_min, soc_max); "
                                   f"allowed [{soc_min:g}, {soc_max:g}]", field="soc_low")
        target = ctx.soc_target
        soc_low = (soc_min + 0.2 * (soc_max - soc_min)) if self.soc_low is None \
            else self.soc_low
        sd = np.zeros(8)
        sd[R_P_ASSIST_W] = self.assist_above * p_rated
        sd[R_ASSIST_SHARE] = self.assist_share
        sd[R_SOC_LOW] = soc_low
        sd[R_SOC_TARGET] = target
        sd[R_SOC_BAND] = self.soc_band
        sd[R_P_CHARGE_W] = self.charge_power_kw * 1e3
        sd[R_REGEN_DOWNHILL] = 1.0 if self.regen_downhill else 0.0
        sd[R_V_MIN] = 2.0
        return StrategyData(sdata=sd)
