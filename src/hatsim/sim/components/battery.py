"""The trailer's traction battery on the e-axle's DC bus: its power limits for the step and
the step itself (:mod:`hatsim.physics.battery`, an equivalent circuit: OCV and resistance
against SOC, Coulomb counting).

The motor draws (or returns) its electric power, and a constant auxiliary load draws its own,
from the bus; the battery supplies the sum at its terminals. Regenerated power the strategy
does not store (the paper's braking assist) goes to a braking resistor instead. A truck
without a battery draws from an unlimited store: no SOC, no ohmic loss, no limits.
"""

from __future__ import annotations

from hatsim.physics.battery import power_limits, step as pack_step
from hatsim.sim.compiled import inline

UNLIMITED_W = 1e12
"""A power limit that never binds [W]."""

LIMIT_MARGIN = 1e-4
"""The fraction the step's power limits are held below the battery's [-]: the e-axle's force
limit is set from them at the speed predicted for the step, and its electric power is taken
at the speed the step reaches, which differs by a part in 1e5 when the speed changes fast."""


@inline
def limits(p, tb, st, sv):
    """The electric power the motor may draw and return this step [W] (fills the step
    record): the battery's terminal limits (voltage, C-rate, SOC window over the step, power
    transfer) less the auxiliary load's share. The draw is negative where the battery cannot
    feed the auxiliaries: the motor must then return at least that much."""
    draw = UNLIMITED_W
    give = UNLIMITED_W
    if p.battery.on > 0:
        p_dis, p_chg = power_limits(tb.battery, st.battery.soc, sv.dt_s)
        aux = p.battery.aux_power_w
        draw = p_dis * (1.0 - LIMIT_MARGIN) - aux
        if p.strategy.store_regen > 0:
            give = p_chg * (1.0 - LIMIT_MARGIN) + aux
    sv.electric_draw_max_w = draw
    sv.electric_return_max_w = give


@inline
def step(p, tb, st, p_motor_w, dt):
    """The battery over the step for the motor's DC power ``p_motor_w`` (> 0 drawing):
    (terminal power, current, ohmic loss, chemical power, power dissipated in the braking
    resistor, auxiliary load served) [W, A, W, W, W, W]; updates the SOC. The auxiliaries are
    served from what the battery can give beyond the motor's draw, and shed where it cannot
    (an empty battery at a stop)."""
    dump = 0.0
    if p_motor_w < 0.0 and p.strategy.store_regen <= 0:
        dump = -p_motor_w
        p_motor_w = 0.0
    aux = p.battery.aux_power_w
    if p.battery.on <= 0:
        p_term = p_motor_w + aux
        return p_term, 0.0, 0.0, p_term, dump, aux
    if aux > 0.0:
        p_dis = power_limits(tb.battery, st.battery.soc, dt)[0]
        aux = min(aux, max(p_dis - p_motor_w, 0.0))
    p_term = p_motor_w + aux
    soc_new, current, loss, chem = pack_step(tb.battery, st.battery.soc, p_term, dt)
    st.battery.soc = soc_new
    return p_term, current, loss, chem, dump, aux
