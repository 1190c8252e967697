"""Traction battery as an equivalent circuit: open-circuit voltage behind a resistance.

A pack of identical cells, ``n_s`` in series and ``n_p`` in parallel, lumped as one cell
(the "Rint" model, [1]_ ch. 2; [2]_ Sect. 4.3):

* open-circuit voltage OCV(SOC) [V], a table linear in SOC between its points;
* internal resistance R(SOC) [ohm], one table for discharging and one for charging;
* capacity Q [C] (Ah x 3600), state of charge SOC in [0, 1].

With the terminal power P and the current I, both positive when discharging,

    P = OCV I - R I^2                                        (power at the terminals)
    I = (OCV - sqrt(OCV^2 - 4 R P)) / (2 R),   P <= OCV^2 / (4 R)
    P_loss = R I^2,   P_chem = OCV I = P + R I^2               (what leaves the store)
    SOC_{k+1} = SOC_k - I dt / Q                             (Coulomb counting, efficiency 1)

([1]_ Eqs. of the OCV-R0 model and the discrete SOC update; [2]_ Sect. 4.3, the quasistatic
battery model and its largest power OCV^2 / (4 R)). The current is computed in the
cancellation-free form I = 2 P / (OCV + sqrt(OCV^2 - 4 R P)), the same root.

Cell data for two chemistries (:data:`NMC`, :data:`LFP`) are scaled to a pack by
:func:`pack_tables`, which returns a :class:`PackTables` of plain float64 arrays. The scalar
functions (:func:`ocv`, :func:`resistance`, :func:`current_from_power`, :func:`power_limits`,
:func:`step`, :func:`terminal_voltage`) and the vectorised :func:`stored_energy_j` and
:func:`soc_from_stored_energy` are plain Python over numpy, registered with numba's
``register_jitable``: they run as they are and compile unchanged into the simulation loop
(``hatsim.sim.compiled.inline``). They contain no ``raise`` and take square roots of clipped
values only; a NaN input gives a NaN output.

References
----------
.. [1] G. L. Plett, *Battery Management Systems, Vol. 1: Battery Modeling*, Artech House,
   2015, ch. 2 (open-circuit voltage, the series resistance R0, Coulomb counting
   z_{k+1} = z_k - eta dt i_k / Q).
.. [2] L. Guzzella and A. Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer, 2013,
   ch. 4, Sect. 4.3 (electrochemical batteries: P = U_oc I - R_i I^2, the current for a
   power, the largest power U_oc^2 / (4 R_i)).
.. [3] C.-H. Chen, F. Brosa Planella, K. O'Regan, D. Gastol, W. D. Widanage, E. Kendrick,
   "Development of experimental techniques for parameterization of multi-scale lithium-ion
   battery models", J. Electrochem. Soc. 167 (2020) 080534 (LG M50 21700 cell,
   graphite-SiOx / NMC811: electrode OCP fits, stoichiometry windows).
.. [4] E. Prada, D. Di Domenico, Y. Creff, J. Bernard, V. Sauvant-Moynot, F. Huet, "A
   simplified electrochemical and thermal aging model of LiFePO4-graphite Li-ion batteries:
   power and capacity fade simulations", J. Electrochem. Soc. 160 (2013) A616 (A123
   ANR26650M1 2.3 Ah cell: electrode geometry and loadings).
.. [5] V. Sulzer, S. G. Marquis, R. Timms, M. Robinson, S. J. Chapman, "Python Battery
   Mathematical Modelling (PyBaMM)", J. Open Res. Softw. 9 (2021) 14; its parameter set
   "Prada2013" (the cell of [4]_ with the graphite OCP of [3]_ and the LFP OCP of [6]_, and
   the electrode stoichiometries at 100 % SOC).
.. [6] S. Afshar, K. Morris, A. Khajepour, "Efficient electrochemical model for lithium-ion
   cells", arXiv:1709.03970 (2017) (LFP OCP fit).
.. [7] LG Chem, INR21700 M50 product specification (5.0 Ah typical, 3.63 V nominal,
   2.50-4.20 V, about 69 g).
.. [8] A123 Systems, ANR26650M1-A data sheet (2.3 Ah, 3.3 V nominal, 2.0-3.6 V, internal
   impedance 8 mOhm at 1 kHz typical, 70 g).
.. [9] batterydesign.net, "Pack gravimetric energy density" (battery pack database:
   148-174 Wh/kg for NMC car packs of 2018-2022).
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np
from hatsim._jit import register_jitable

from hatsim.errors import HatsimInputError, is_number

C_PER_AH = 3600.0
"""Coulombs per ampere-hour [C/Ah]."""
MAX_PACK_VOLTAGE_V = 1500.0
"""Highest nominal pack voltage accepted [V]: the upper end of voltage class B (DC) of
UNECE Regulation No. 100, which covers the traction systems of road vehicles."""

# ---- positions in PackTables.scalars ---------------------------------------------------------
(S_CAPACITY_C, S_V_MIN_V, S_V_MAX_V, S_I_DIS_MAX_A, S_I_CHG_MAX_A, S_SOC_MIN, S_SOC_MAX,
 S_N_SERIES, S_N_PARALLEL) = range(9)
N_SCALARS = 9
"""Length of ``PackTables.scalars``; the ``S_*`` constants are the positions in it:

====================  ========================================================================
``S_CAPACITY_C``      pack capacity Q = n_p Ah_cell x 3600 [C]
``S_V_MIN_V``         lowest terminal voltage while discharging, n_s V_min,cell [V]
``S_V_MAX_V``         highest terminal voltage while charging, n_s V_max,cell [V]
``S_I_DIS_MAX_A``     largest discharge current, C_dis x n_p Ah_cell [A]
``S_I_CHG_MAX_A``     largest charge current (a magnitude), C_chg x n_p Ah_cell [A]
``S_SOC_MIN``         lowest state of charge the pack may reach [-]
``S_SOC_MAX``         highest state of charge the pack may reach [-]
``S_N_SERIES``        cells in series n_s (a whole number, as a float) [-]
``S_N_PARALLEL``      strings in parallel n_p (a whole number, as a float) [-]
====================  ========================================================================
"""

PACK_TABLES = (
    ("soc", "(n,) SOC grid, strictly increasing [-]"),
    ("ocv_v", "(n,) open-circuit voltage of the pack at the grid points, > 0 [V]"),
    ("r_dis_ohm", "(n,) internal resistance of the pack when discharging, >= 0 [ohm]"),
    ("r_chg_ohm", "(n,) internal resistance of the pack when charging, >= 0 [ohm]"),
    ("scalars", "(N_SCALARS,) constants at the positions S_* (see N_SCALARS)"),
)
"""The arrays of a :class:`PackTables` (name, shape and meaning), in field order. All are
read-only C-contiguous float64 arrays, so a compiled loop can carry them."""

PackTables = collections.namedtuple("PackTables", [name for name, _ in PACK_TABLES])
PackTables.__doc__ = """Pack-level tables of the equivalent circuit (fields: :data:`PACK_TABLES`).

Between grid points the tables are linear in SOC; outside the grid they are constant.
Build one with :func:`pack_tables` (from a cell chemistry) or :func:`tables_from_arrays`
(from pack-level arrays); both check the values.
"""


# --------------------------------------------------------------------------------------------
# Checking values
# --------------------------------------------------------------------------------------------

def _number(value, field, source, lo=None, hi=None, lo_open=False, hi_open=False):
    """``value`` as a float, checked to be a finite number within the given bounds."""
    lo_s = "" if lo is None else ("> " if lo_open else ">= ") + f"{lo:g}"
    hi_s = "" if hi is None else ("< " if hi_open else "<= ") + f"{hi:g}"
    allowed = " and ".join(s for s in (lo_s, hi_s) if s) or "finite"
    if not is_number(value) or not math.isfinite(float(value)):
        raise HatsimInputError(f"{field} = {value!r} must be a finite number ({allowed})",
                               source=source, field=field)
    v = float(value)
    bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
    bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
    if bad_lo or bad_hi:
        raise HatsimInputError(f"{field} = {v!r} is outside the allowed range ({allowed})",
                               source=source, field=field)
    return v


def _table(values, field, source, n=None, lo=None, lo_open=False):
    """``values`` as a float64 array: 1-D, finite, of length n (or strictly increasing with
    at least 2 points when n is None), each above ``lo``."""
    try:
        a = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise HatsimInputError(f"{field} must be numbers", source=source,
                               field=field) from None
    if a.ndim != 1:
        raise HatsimInputError(f"{field} must be a 1-D table, not of shape {a.shape}",
                               source=source, field=field)
    if n is None:
        if a.size < 2:
            raise HatsimInputError(f"{field} needs at least 2 points, has {a.size}",
                                   source=source, field=field)
    elif a.size != n:
        raise HatsimInputError(f"{field} has {a.size} values for {n} SOC points",
                               source=source, field=field)
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise HatsimInputError(f"{field}[{bad[0]}] = {float(a[bad[0]])!r} must be finite",
                               source=source, field=field)
    if n is None:
        bad = np.flatnonzero(np.diff(a) <= 0.0)
        if bad.size:
            raise HatsimInputError(f"{field} must be strictly increasing: {field}"
                                   f"[{bad[0] + 1}] = {float(a[bad[0] + 1])!r} follows "
                                   f"{float(a[bad[0]])!r}", source=source, field=field)
    if lo is not None:
        bad = np.flatnonzero(a <= lo if lo_open else a < lo)
        if bad.size:
            rule = ("> " if lo_open else ">= ") + f"{lo:g}"
            raise HatsimInputError(f"{field}[{bad[0]}] = {float(a[bad[0]])!r} is outside "
                                   f"the allowed range ({rule})", source=source, field=field)
    return a


def _readonly(a):
    """A read-only C-contiguous float64 copy of ``a``."""
    a = np.array(a, dtype=np.float64, order="C", copy=True)
    a.setflags(write=False)
    return a



# --------------------------------------------------------------------------------------------
# Cell chemistries
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Chemistry:
    """One reference cell of a chemistry: its tables and ratings (cell level).

    Attributes
    ----------
    name : str
        Short name (``"NMC"``, ``"LFP"``).
    cell : str
        The reference cell the numbers describe.
    soc : tuple of float
        SOC grid, strictly increasing from 0 to 1 [-].
    ocv_v : tuple of float
        Open-circuit voltage at the grid points [V].
    r_dis_ohm, r_chg_ohm : tuple of float
        Internal resistance at the grid points, discharging and charging [ohm].
    capacity_ah : float
        Nominal capacity [Ah] (the span of SOC 0..1).
    nominal_voltage_v : float
        Nominal voltage of the data sheet [V]; with the capacity it gives the nominal energy
        that :func:`pack_tables` sizes the pack by.
    v_min_v, v_max_v : float
        Discharge cut-off and charge end voltage [V].
    pack_kg_per_kwh : float
        Typical mass of a pack of this chemistry per kWh of nominal energy [kg/kWh].
    """

    name: str
    cell: str
    soc: tuple
    ocv_v: tuple
    r_dis_ohm: tuple
    r_chg_ohm: tuple
    capacity_ah: float
    nominal_voltage_v: float
    v_min_v: float
    v_max_v: float
    pack_kg_per_kwh: float

    def __post_init__(self):
        src = f"chemistry {self.name}"
        soc = _table(self.soc, "soc", src)
        if soc[0] != 0.0 or soc[-1] != 1.0:
            raise HatsimInputError(f"soc runs from {float(soc[0])!r} to {float(soc[-1])!r}: "
                                   "it must run from 0 to 1", source=src, field="soc")
        for name in ("ocv_v", "r_dis_ohm", "r_chg_ohm"):
            _table(getattr(self, name), name, src, n=soc.size,
                   lo=0.0, lo_open=(name == "ocv_v"))
        for name in ("capacity_ah", "nominal_voltage_v", "v_min_v", "v_max_v",
                     "pack_kg_per_kwh"):
            _number(getattr(self, name), name, src, lo=0.0, lo_open=True)
        if not self.v_min_v < self.v_max_v:
            raise HatsimInputError(f"v_min_v = {self.v_min_v!r} must be below v_max_v = "
                                   f"{self.v_max_v!r}", source=src, field="v_min_v")

    @property
    def nominal_energy_wh(self) -> float:
        """Nominal energy of the cell, capacity x nominal voltage [Wh]."""
        return self.capacity_ah * self.nominal_voltage_v


SOC_GRID = (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98, 1.0)
"""SOC grid of the chemistry tables [-]: 0.1 steps, refined towards both ends, where the
open-circuit voltage bends."""

_NMC_R_OHM = (0.0505, 0.0450, 0.0407, 0.0369, 0.0332, 0.0314, 0.0305, 0.0300, 0.0299, 0.0302,
              0.0309, 0.0325, 0.0338, 0.0349, 0.0359)
_LFP_R_OHM = (0.0166, 0.0142, 0.0128, 0.0116, 0.0107, 0.0103, 0.0101, 0.0100, 0.0100, 0.0100,
              0.0101, 0.0103, 0.0104, 0.0105, 0.0106)
"""Cell resistance against SOC_GRID [ohm], the same charging and discharging (the
chemistries' notes below say why)."""

NMC = Chemistry(
    name="NMC",
    cell="LG M50 (INR21700 M50), graphite-SiOx / NMC811, 5.0 Ah",
    soc=SOC_GRID,
    ocv_v=(2.498, 2.837, 3.073, 3.258, 3.449, 3.548, 3.634, 3.708, 3.809, 3.924, 4.022,
           4.094, 4.116, 4.156, 4.193),
    r_dis_ohm=_NMC_R_OHM,
    r_chg_ohm=_NMC_R_OHM,             # symmetric Butler-Volmer: see below
    capacity_ah=5.0,
    nominal_voltage_v=3.63,
    v_min_v=2.5,
    v_max_v=4.2,
    pack_kg_per_kwh=6.5,
)
"""Graphite-SiOx / NMC811 cell: the LG M50 21700 cell as parameterised by Chen et
al. [3]_.

* **OCV**: computed, not measured at these points: OCV = U_p(y) - U_n(x) from the electrode
  OCP fits of [3]_ (their Eqs. for the NMC811 and the graphite-SiOx half cells), with the
  stoichiometries linear in SOC between those of [3]_ at 0 % SOC (x = 0.0279, y = 0.9084) and
  at 100 % SOC (x = 0.9014, y = 0.2661); rounded to 1 mV. The table runs from 2.498 V to
  4.193 V, the cell's limits of 2.5 V and 4.2 V to rounding.
* **Capacity, voltages**: 5.0 Ah, 3.63 V nominal, 2.5-4.2 V ([3]_, [7]_).
* **Resistance**: not a measured table. The magnitude is a typical figure: a 10-s DC
  resistance of 30 mOhm at 50 % SOC and 25 degC for a 5 Ah 21700 energy cell. Its rise
  towards the ends of the SOC window follows a stated physical argument: half of the
  mid-SOC resistance is taken as ohmic (electrolyte, contacts; independent of SOC) and half
  as charge transfer, split equally between the electrodes; the charge-transfer resistance
  of an electrode is inversely proportional to its exchange-current density, which for a
  solid-solution electrode varies as sqrt(theta (1 - theta)) with its stoichiometry theta
  (Butler-Volmer kinetics, as in [3]_). So R(SOC) = R_50 [0.5 + 0.25 (f_n + f_p)],
  f = sqrt(theta_50 (1 - theta_50)) / sqrt(theta (1 - theta)), with the stoichiometries
  above: x 1.68 at 0 % SOC, x 1.20 at 100 %; rounded to 0.1 mOhm. The linearised
  symmetric Butler-Volmer resistance is the same in both directions, so the charge table
  equals the discharge table (measured asymmetries are not modelled).
* **Pack mass**: 6.5 kg/kWh (about 155 Wh/kg at pack level), a typical figure, in the range
  of NMC car packs of 2018-2022 (148-174 Wh/kg, [9]_); the cell itself stores about
  263 Wh/kg (18.15 Wh in 69 g, [7]_). Truck packs with heavier housings can be lower.
"""

LFP = Chemistry(
    name="LFP",
    cell="A123 ANR26650M1-A, graphite / LiFePO4, 2.3 Ah",
    soc=SOC_GRID,
    ocv_v=(2.044, 2.483, 2.794, 2.981, 3.169, 3.206, 3.253, 3.266, 3.269, 3.274, 3.310,
           3.314, 3.316, 3.350, 3.598),
    r_dis_ohm=_LFP_R_OHM,
    r_chg_ohm=_LFP_R_OHM,
    capacity_ah=2.3,
    nominal_voltage_v=3.3,
    v_min_v=2.0,
    v_max_v=3.6,
    pack_kg_per_kwh=8.0,
)
"""Graphite / LiFePO4 cell: the A123 ANR26650M1 cell of Prada et al. [4]_ as
parameterised in PyBaMM's "Prada2013" set [5]_.

* **OCV**: computed, not measured at these points: OCV = U_p(y) - U_n(x) with the LFP OCP
  fit of [6]_ and the graphite OCP fit of [3]_ (the two that set uses), the stoichiometries
  of that set at 100 % SOC (x = 0.81, y = 0.0038), and the electrode capacities of the
  geometry of [4]_ (negative 2.907 Ah, positive 3.292 Ah): SOC 0 lies 2.3 Ah of discharge
  below 100 % (x = 0.0188, y = 0.7025). Rounded to 1 mV; the table runs from 2.044 V to
  3.598 V (cell limits 2.0 V and 3.6 V). Its plateau (3.17-3.32 V) lies some 50-100 mV
  below the measured plateau of the A123 cell (about 3.3 V), because the set uses the OCP of
  a graphite-SiOx electrode; its mean is 3.19 V against the nominal 3.3 V.
* **Capacity, voltages**: 2.3 Ah, 3.3 V nominal, 2.0-3.6 V ([4]_, [8]_).
* **Resistance**: not a measured table. The magnitude is a typical figure: a 10-s DC
  resistance of 10 mOhm at 50 % SOC and 25 degC, about 1.25 times the data sheet's 1 kHz
  impedance of 8 mOhm [8]_. The rise towards the SOC ends follows the argument given for
  :data:`NMC` (half ohmic, half charge transfer split between the electrodes, exchange
  current ~ sqrt(theta (1 - theta))), applied to the graphite electrode only: LiFePO4
  reacts in two phases, so the composition at its reacting interface, and with it its
  exchange current, does not follow the mean stoichiometry (f_p = 1). This gives x 1.66 at
  0 % SOC and x 1.06 at 100 %; rounded to 0.1 mOhm. Charge equals discharge, as for NMC.
* **Pack mass**: 8.0 kg/kWh (125 Wh/kg at pack level), a typical figure for packs of LFP
  energy cells. The reference cell is a power cell (108 Wh/kg: 7.59 Wh in 70 g, [8]_); a
  pack of it would weigh about 13 kg/kWh at a cell-to-pack mass ratio of 0.7.
"""

CHEMISTRIES = {"NMC": NMC, "LFP": LFP}
"""The chemistries by name."""


# --------------------------------------------------------------------------------------------
# Building the tables
# --------------------------------------------------------------------------------------------

def tables_from_arrays(soc, ocv_v, r_dis_ohm, r_chg_ohm, *, capacity_c, v_min_v, v_max_v,
                       i_dis_max_a, i_chg_max_a, soc_min=0.0, soc_max=1.0, n_series=1,
                       n_parallel=1, source="battery") -> PackTables:
    """A :class:`PackTables` from pack-level arrays and limits, checked.

    Parameters
    ----------
    soc : array_like, shape (n,)
        SOC grid, strictly increasing, n >= 2 [-].
    ocv_v : array_like, shape (n,)
        Open-circuit voltage at the grid points, > 0 [V].
    r_dis_ohm, r_chg_ohm : array_like, shape (n,)
        Internal resistance when discharging and when charging, >= 0 [ohm].
    capacity_c : float
        Capacity Q, > 0 [C].
    v_min_v, v_max_v : float
        Terminal-voltage limits, 0 <= v_min_v < v_max_v [V].
    i_dis_max_a, i_chg_max_a : float
        Largest discharge and charge currents (magnitudes), > 0 [A].
    soc_min, soc_max : float
        SOC window, 0 <= soc_min < soc_max <= 1 [-].
    n_series, n_parallel : int
        Cells in series and strings in parallel, >= 1 (recorded in ``scalars``) [-].
    source : str
        Named in error messages.

    Raises
    ------
    HatsimInputError
        A value is missing, malformed or outside its range; the message names the field,
        the value and the allowed range.
    """
    s = _table(soc, "soc", source)
    ocv_a = _table(ocv_v, "ocv_v", source, n=s.size, lo=0.0, lo_open=True)
    r_d = _table(r_dis_ohm, "r_dis_ohm", source, n=s.size, lo=0.0)
    r_c = _table(r_chg_ohm, "r_chg_ohm", source, n=s.size, lo=0.0)
    q = _number(capacity_c, "capacity_c", source, lo=0.0, lo_open=True)
    v_lo = _number(v_min_v, "v_min_v", source, lo=0.0)
    v_hi = _number(v_max_v, "v_max_v", source, lo=v_lo, lo_open=True)
    i_d = _number(i_dis_max_a, "i_dis_max_a", source, lo=0.0, lo_open=True)
    i_c = _number(i_chg_max_a, "i_chg_max_a", source, lo=0.0, lo_open=True)
    z_lo = _number(soc_min, "soc_min", source, lo=0.0, hi=1.0, hi_open=True)
    z_hi = _number(soc_max, "soc_max", source, lo=z_lo, hi=1.0, lo_open=True)
    ns = _number(n_series, "n_series", source, lo=1.0)
    npar = _number(n_parallel, "n_parallel", source, lo=1.0)
    scalars = np.empty(N_SCALARS)
    scalars[S_CAPACITY_C] = q
    scalars[S_V_MIN_V] = v_lo
    scalars[S_V_MAX_V] = v_hi
    scalars[S_I_DIS_MAX_A] = i_d
    scalars[S_I_CHG_MAX_A] = i_c
    scalars[S_SOC_MIN] = z_lo
    scalars[S_SOC_MAX] = z_hi
    scalars[S_N_SERIES] = ns
    scalars[S_N_PARALLEL] = npar
    return PackTables(_readonly(s), _readonly(ocv_a), _readonly(r_d), _readonly(r_c),
                      _readonly(scalars))


def _chemistry(chemistry) -> Chemistry:
    if isinstance(chemistry, Chemistry):
        return chemistry
    if isinstance(chemistry, str) and chemistry.upper() in CHEMISTRIES:
        return CHEMISTRIES[chemistry.upper()]
    raise HatsimInputError(f"chemistry = {chemistry!r}: allowed {', '.join(CHEMISTRIES)} "
                           "(or a hatsim.physics.battery.Chemistry)", source="battery",
                           field="chemistry")


def pack_sizes(chemistry, capacity_kwh, nominal_voltage_v) -> tuple[int, int]:
    """Cells in series and strings in parallel for a pack's nominal energy and voltage.

    n_s = round(V_pack / V_cell), n_p = round(E_pack / (n_s Ah_cell V_cell)), each rounded to
    the nearest whole number (halves up), with V_cell and Ah_cell the cell's nominal voltage
    and capacity. The pack's nominal energy n_s n_p Ah_cell V_cell therefore differs from
    ``capacity_kwh`` by up to half a string.

    Parameters
    ----------
    chemistry : Chemistry or str
        The cell (:data:`NMC`, :data:`LFP`, or their names).
    capacity_kwh : float
        Nominal energy of the pack, > 0 [kWh].
    nominal_voltage_v : float
        Nominal voltage of the pack, from half the cell's nominal voltage to
        :data:`MAX_PACK_VOLTAGE_V` [V].

    Returns
    -------
    (int, int)
        n_s, n_p.
    """
    chem = _chemistry(chemistry)
    src = f"battery pack ({chem.name})"
    e_kwh = _number(capacity_kwh, "capacity_kwh", src, lo=0.0, lo_open=True)
    v_pack = _number(nominal_voltage_v, "nominal_voltage_v", src,
                     lo=0.5 * chem.nominal_voltage_v, hi=MAX_PACK_VOLTAGE_V)
    n_s = max(1, int(math.floor(v_pack / chem.nominal_voltage_v + 0.5)))
    string_kwh = n_s * chem.nominal_energy_wh / 1000.0
    n_p = int(math.floor(e_kwh / string_kwh + 0.5))
    if n_p < 1:
        raise HatsimInputError(f"capacity_kwh = {e_kwh!r} is less than half a string of "
                               f"{n_s} cells ({string_kwh:.4g} kWh) at {v_pack:g} V: allowed "
                               f">= {0.5 * string_kwh:.4g}", source=src, field="capacity_kwh")
    return n_s, n_p


def pack_tables(chemistry, capacity_kwh, nominal_voltage_v, soc_min, soc_max,
                max_discharge_c, max_charge_c) -> PackTables:
    """Scale a cell to a pack of n_s cells in series and n_p strings in parallel.

    Pack OCV = n_s OCV_cell, pack R = R_cell n_s / n_p (each of the n_p strings is n_s cells
    in series), capacity Q = n_p Ah_cell x 3600 [C], voltage limits n_s V_min,cell and
    n_s V_max,cell, current limits C x n_p Ah_cell ([1]_ ch. 2; n_s, n_p from
    :func:`pack_sizes`).

    Parameters
    ----------
    chemistry : Chemistry or str
        The cell (:data:`NMC`, :data:`LFP`, or their names).
    capacity_kwh : float
        Nominal energy of the pack, > 0 [kWh].
    nominal_voltage_v : float
        Nominal voltage of the pack [V] (see :func:`pack_sizes`).
    soc_min, soc_max : float
        SOC window the pack is used in, 0 <= soc_min < soc_max <= 1 [-].
    max_discharge_c, max_charge_c : float
        Largest discharge and charge currents as C-rates, > 0 [1/h].

    Returns
    -------
    PackTables

    Raises
    ------
    HatsimInputError
        A value is outside its range; the message names the field, the value and the
        allowed range.
    """
    chem = _chemistry(chemistry)
    src = f"battery pack ({chem.name})"
    n_s, n_p = pack_sizes(chem, capacity_kwh, nominal_voltage_v)
    c_dis = _number(max_discharge_c, "max_discharge_c", src, lo=0.0, lo_open=True)
    c_chg = _number(max_charge_c, "max_charge_c", src, lo=0.0, lo_open=True)
    z_lo = _number(soc_min, "soc_min", src, lo=0.0, hi=1.0, hi_open=True)
    z_hi = _number(soc_max, "soc_max", src, lo=z_lo, hi=1.0, lo_open=True)
    ah = n_p * chem.capacity_ah
    r_scale = n_s / n_p
    return tables_from_arrays(
        chem.soc, n_s * np.asarray(chem.ocv_v), r_scale * np.asarray(chem.r_dis_ohm),
        r_scale * np.asarray(chem.r_chg_ohm), capacity_c=ah * C_PER_AH,
        v_min_v=n_s * chem.v_min_v, v_max_v=n_s * chem.v_max_v, i_dis_max_a=c_dis * ah,
        i_chg_max_a=c_chg * ah, soc_min=z_lo, soc_max=z_hi, n_series=n_s, n_parallel=n_p,
        source=src)


def pack_mass_kg(chemistry, capacity_kwh) -> float:
    """Typical pack mass for a nominal energy, ``pack_kg_per_kwh`` x E [kg]."""
    chem = _chemistry(chemistry)
    e_kwh = _number(capacity_kwh, "capacity_kwh", f"battery pack ({chem.name})", lo=0.0,
                    lo_open=True)
    return chem.pack_kg_per_kwh * e_kwh


# --------------------------------------------------------------------------------------------
# Scalar kernels (numba-compilable)
# --------------------------------------------------------------------------------------------

@register_jitable
def _interp(xs, ys, x):
    """Linear interpolation of the table (xs, ys) at x, constant outside (scalar)."""
    n = xs.size
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = min(np.searchsorted(xs, x) - 1, n - 2)   # xs[i] < x <= xs[i + 1]; NaN stays in range
    return ys[i] + (x - xs[i]) * (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])


@register_jitable
def ocv(tables, soc):
    """Open-circuit voltage of the pack, OCV(SOC) [V].

    Linear between the table's points, constant outside them ([1]_ ch. 2).

    Parameters
    ----------
    tables : PackTables
    soc : float
        State of charge [-].
    """
    return _interp(tables.soc, tables.ocv_v, soc)


@register_jitable
def resistance(tables, soc, discharging):
    """Internal resistance of the pack, R(SOC) [ohm].

    Parameters
    ----------
    tables : PackTables
    soc : float
        State of charge [-].
    discharging : bool
        True: the discharge table; False: the charge table.
    """
    if discharging:
        return _interp(tables.soc, tables.r_dis_ohm, soc)
    return _interp(tables.soc, tables.r_chg_ohm, soc)


@register_jitable
def current_at(ocv_v, r_ohm, p_w):
    """Current for a terminal power at a known OCV and resistance, I = 2 P / (OCV +
    sqrt(max(OCV^2 - 4 R P, 0))) [A] (:func:`current_from_power`, without its lookups and
    its infeasible case: beyond the largest power the root is taken at 0). Scalars, or
    arrays from Python."""
    return 2.0 * p_w / (ocv_v + np.sqrt(np.maximum(ocv_v * ocv_v - 4.0 * r_ohm * p_w, 0.0)))


@register_jitable
def _operating_point(tables, soc, p_w):
    """Current, feasibility, OCV and R for a terminal power (see :func:`current_from_power`)."""
    v = ocv(tables, soc)
    r = resistance(tables, soc, p_w > 0.0)
    disc = v * v - 4.0 * r * p_w
    feasible = not disc < 0.0          # NaN power: "feasible", and the current is NaN
    if feasible:
        current = current_at(v, r, p_w)
    else:                              # only when r p > 0, so r > 0
        current = 0.5 * v / r
    return current, feasible, v, r


@register_jitable
def current_from_power(tables, soc, p_w):
    """Current for a terminal power: the root of P = OCV I - R I^2 nearer zero [A].

    I = (OCV - sqrt(OCV^2 - 4 R P)) / (2 R) = 2 P / (OCV + sqrt(OCV^2 - 4 R P))
    ([2]_ Sect. 4.3), with R the discharge resistance for P > 0 and the charge resistance
    for P < 0; the second form has no cancellation and holds for R = 0 (I = P / OCV).

    Parameters
    ----------
    tables : PackTables
    soc : float
        State of charge [-].
    p_w : float
        Terminal power, positive when discharging [W].

    Returns
    -------
    current_a : float
        Current, positive when discharging [A].
    feasible : bool
        False when P > OCV^2 / (4 R), more than the source can give: no current gives that
        power. The current returned then is OCV / (2 R), the current of the largest power
        OCV^2 / (4 R). Charging (P <= 0) is always feasible here; its limits are those of
        :func:`power_limits`.
    """
    current, feasible, _, _ = _operating_point(tables, soc, p_w)
    return current, feasible


@register_jitable
def terminal_voltage(tables, soc, current_a):
    """Terminal voltage OCV - R I [V] ([1]_ ch. 2), R of the current's direction.

    Parameters
    ----------
    tables : PackTables
    soc : float
        State of charge [-].
    current_a : float
        Current, positive when discharging [A].
    """
    return ocv(tables, soc) - resistance(tables, soc, current_a > 0.0) * current_a


@register_jitable
def power_limits(tables, soc, dt_s):
    """Largest discharge and charge terminal powers for a step of ``dt_s`` [W].

    Each limit is a current limit turned into power; the smallest binds. Discharging
    (I > 0, R = R_dis, P = OCV I - R I^2, increasing in I up to OCV / (2 R)):

    (a) voltage: OCV - R I >= V_min,  I <= (OCV - V_min) / R;
    (b) C-rate: I <= I_dis,max;
    (c) SOC window over the step: SOC - I dt / Q >= soc_min,  I <= (SOC - soc_min) Q / dt;
    (d) power transfer: I <= OCV / (2 R), P <= OCV^2 / (4 R) ([2]_ Sect. 4.3).

    Charging (current magnitude J = -I, R = R_chg, power taken |P| = OCV J + R J^2):

    (a) voltage: OCV + R J <= V_max,  J <= (V_max - OCV) / R;
    (b) C-rate: J <= I_chg,max;
    (c) SOC window: SOC + J dt / Q <= soc_max,  J <= (soc_max - SOC) Q / dt.

    OCV and R are taken at the step's start SOC, as :func:`step` does, so a power within a
    limit keeps that step within (a)-(d) to round-off. Limits with R = 0 or dt <= 0 do not
    bind.

    Parameters
    ----------
    tables : PackTables
    soc : float
        State of charge at the step's start [-].
    dt_s : float
        Step length, > 0 [s].

    Returns
    -------
    p_discharge_max_w : float
        Largest terminal power the pack can give, >= 0 [W].
    p_charge_max_w : float
        Largest terminal power it can take, as a positive number, >= 0 [W].
        Both are 0 where a limit is already reached: at soc_min (discharge) and soc_max
        (charge), or where OCV is already at V_min (discharge) or V_max (charge).
    """
    sc = tables.scalars
    q = sc[S_CAPACITY_C]
    v = ocv(tables, soc)
    r_d = resistance(tables, soc, True)
    r_c = resistance(tables, soc, False)

    i_lim = sc[S_I_DIS_MAX_A]
    j_lim = sc[S_I_CHG_MAX_A]
    if r_d > 0.0:
        i_lim = min(i_lim, (v - sc[S_V_MIN_V]) / r_d, 0.5 * v / r_d)
    if r_c > 0.0:
        j_lim = min(j_lim, (sc[S_V_MAX_V] - v) / r_c)
    if dt_s > 0.0:
        i_lim = min(i_lim, (soc - sc[S_SOC_MIN]) * q / dt_s)
        j_lim = min(j_lim, (sc[S_SOC_MAX] - soc) * q / dt_s)
    i_lim = max(i_lim, 0.0)
    j_lim = max(j_lim, 0.0)
    return i_lim * (v - r_d * i_lim), j_lim * (v + r_c * j_lim)


@register_jitable
def step(tables, soc, p_w, dt_s):
    """One explicit step of the pack for a terminal power held over ``dt_s``.

    OCV and R are taken at the step's start SOC (explicit Euler; [1]_ ch. 2 discrete
    model):

        I = current for P (:func:`current_from_power`),
        P_loss = R I^2,  P_chem = OCV I = P + P_loss,
        SOC_new = SOC - I dt / Q   (Coulomb counting, coulombic efficiency 1).

    The step does not apply :func:`power_limits`; the caller keeps P within them. For a
    power beyond OCV^2 / (4 R) it runs at the current of the largest power, so the terminal
    power is then P_chem - P_loss = OCV^2 / (4 R), less than asked.

    Parameters
    ----------
    tables : PackTables
    soc : float
        State of charge at the step's start [-].
    p_w : float
        Terminal power, positive when discharging [W].
    dt_s : float
        Step length [s].

    Returns
    -------
    soc_new : float
        State of charge after the step [-].
    current_a : float
        Current, positive when discharging [A].
    loss_w : float
        Ohmic loss R I^2, >= 0 [W].
    chemical_power_w : float
        Power leaving the store, OCV I, positive when discharging [W].
    """
    current, _, v, r = _operating_point(tables, soc, p_w)
    soc_new = soc - current * dt_s / tables.scalars[S_CAPACITY_C]
    return soc_new, current, r * current * current, v * current


@register_jitable
def _energy_nodes(xs, ys):
    """Integral of OCV from SOC 0 to each grid point [V] (OCV constant below xs[0])."""
    n = xs.size
    e = np.empty(n)
    e[0] = xs[0] * ys[0]
    e[1:] = e[0] + np.cumsum(0.5 * (ys[1:] + ys[:-1]) * (xs[1:] - xs[:-1]))
    return e


@register_jitable
def stored_energy_j(tables, soc):
    """Energy in the store, E(SOC) = Q int_0^SOC OCV(s) ds [J]; vectorised over ``soc``.

    Exact for the piecewise-linear table (trapezoids between the points, the part of the
    last one up to SOC included); outside the grid OCV is constant, so E is linear there
    (and negative below SOC 0). The chemical energy a discharge takes from the store is
    E(SOC_start) - E(SOC_end) ([2]_ Sect. 4.3: the store's power is U_oc I).

    Parameters
    ----------
    tables : PackTables
    soc : float or ndarray
        State of charge [-].

    Returns
    -------
    float or ndarray
        E [J], of the shape of ``soc``.
    """
    xs = tables.soc
    ys = tables.ocv_v
    n = xs.size
    e_nodes = _energy_nodes(xs, ys)
    s_in = np.minimum(np.maximum(soc, xs[0]), xs[n - 1])
    i = np.minimum(np.searchsorted(xs, s_in, side="right") - 1, n - 2)
    v_in = ys[i] + (s_in - xs[i]) * (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
    e = e_nodes[i] + 0.5 * (s_in - xs[i]) * (ys[i] + v_in) + (soc - s_in) * v_in
    return tables.scalars[S_CAPACITY_C] * e


@register_jitable
def soc_from_stored_energy(tables, e_j):
    """State of charge that holds the energy ``e_j``, the inverse of :func:`stored_energy_j`
    [-]; vectorised over ``e_j``.

    In a cell of the table, E / Q - e_i = OCV_i ds + k ds^2 / 2 (k the cell's OCV slope), so
    ds = 2 d / (OCV_i + sqrt(OCV_i^2 + 2 k d)) with d = E / Q - e_i, the root that is 0 at
    d = 0 (no cancellation, and k = 0 gives d / OCV_i). Outside the grid, E is linear and so
    is its inverse. Needs OCV > 0 (which the tables' builders check).

    Parameters
    ----------
    tables : PackTables
    e_j : float or ndarray
        Stored energy [J].

    Returns
    -------
    float or ndarray
        SOC [-], of the shape of ``e_j``.
    """
    xs = tables.soc
    ys = tables.ocv_v
    n = xs.size
    e_nodes = _energy_nodes(xs, ys)
    e = e_j / tables.scalars[S_CAPACITY_C]
    e_in = np.minimum(np.maximum(e, e_nodes[0]), e_nodes[n - 1])
    i = np.minimum(np.searchsorted(e_nodes, e_in, side="right") - 1, n - 2)
    k = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
    d = e_in - e_nodes[i]
    ds = 2.0 * d / (ys[i] + np.sqrt(np.maximum(ys[i] * ys[i] + 2.0 * k * d, 0.0)))
    v_in = ys[i] + k * ds
    return xs[i] + ds + (e - e_in) / v_in


__all__ = ["C_PER_AH", "MAX_PACK_VOLTAGE_V", "N_SCALARS", "PACK_TABLES",
           "S_CAPACITY_C", "S_V_MIN_V", "S_V_MAX_V", "S_I_DIS_MAX_A", "S_I_CHG_MAX_A",
           "S_SOC_MIN", "S_SOC_MAX", "S_N_SERIES", "S_N_PARALLEL", "SOC_GRID", "NMC", "LFP",
           "CHEMISTRIES", "Chemistry", "PackTables", "tables_from_arrays", "pack_sizes",
           "pack_tables", "pack_mass_kg", "ocv", "resistance", "current_from_power",
           "terminal_voltage", "power_limits", "step", "stored_energy_j",
           "soc_from_stored_energy"]
