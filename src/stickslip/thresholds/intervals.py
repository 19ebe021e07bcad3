"""The voltage intervals of existence and stability of the equilibria (Figs. 6-8, Appendix A).

- :data:`INTERVAL_DESCRIPTIONS`, :class:`StabilityIntervals` -- the intervals and their meaning;
- :func:`stability_intervals` -- the intervals that the paper draws per friction type (global
  and local asymptotic stability of the equilibrium set and of the isolated equilibria), and
  the images under ``u(omega)`` of the velocity intervals where criterion (10) or the local
  sector condition (eqs. 19, 21) holds.
"""

from __future__ import annotations

from dataclasses import dataclass

from .hopf import HopfVelocities
from .negative_damping import NegativeDamping
from .quantities import INF, Intervals, json_number
from .scan import VelocityScan

INTERVAL_DESCRIPTIONS: dict[str, str] = {
    "equilibrium_set_exists": "the equilibrium set E (8)-(9) exists: 0 <= u_c <= u_E",
    "isolated_equilibria_exist": "eq. (6) has a root omega_eq > 0 (u_c >= inf of u(omega))",
    "gas": "global asymptotic stability of the equilibria (set or isolated) as drawn in "
    "Figs. 6-8 (Appendix A); e.g. (0, u_g1) U (u_g2, inf) for type 7a",
    "gas_isolated": "global asymptotic stability of the isolated equilibria (incremental "
    "sector condition (15) for all omega, Appendix A)",
    "gas_equilibrium_set": "global asymptotic stability of the equilibrium set (Appendix A, "
    "refs. [23, 24]): types 6 and 7a only",
    "las_equilibrium_set": "local asymptotic stability of the equilibrium set (Appendix A): "
    "types 6, 7a, 7c; for 8a only Lyapunov stability of its interior points",
    "lyapunov_stable_equilibrium_set": "Lyapunov stability of (at least) the interior points of "
    "the equilibrium set (Appendix A)",
    "las_isolated": "local asymptotic stability of the isolated equilibria by criterion (10) "
    "(d_l > d_min; c_theta = 0): e.g. (u_E, u_h1) U (u_h2, inf)",
    "sector_local_isolated": "Lyapunov-based (local) asymptotic stability of the isolated "
    "equilibria, dT_cl/domega > 0 at omega_eq (eqs. 19, 21): e.g. (u_E, u_1) U (u_2, inf)",
}


@dataclass(frozen=True, slots=True)
class StabilityIntervals:
    """Voltage intervals [V] of existence and stability (Figs. 6-8, Appendix A).

    Each field is a tuple of ``(low, high)`` pairs with ``high`` possibly ``inf``; see
    :data:`INTERVAL_DESCRIPTIONS` (and :meth:`Thresholds.to_dict`) for their meaning.
    """

    equilibrium_set_exists: Intervals
    isolated_equilibria_exist: Intervals
    gas: Intervals
    gas_isolated: Intervals
    gas_equilibrium_set: Intervals
    las_equilibrium_set: Intervals
    lyapunov_stable_equilibrium_set: Intervals
    las_isolated: Intervals
    sector_local_isolated: Intervals

    def to_dict(self) -> dict[str, object]:
        return {
            key: {
                "value": [[json_number(lo), json_number(hi)] for lo, hi in getattr(self, key)],
                "unit": "V",
                "description": desc,
            }
            for key, desc in INTERVAL_DESCRIPTIONS.items()
        }


def stability_intervals(
    scan: VelocityScan,
    damping_range: NegativeDamping,
    hopf: HopfVelocities,
    *,
    u_E: float,
    u_iso: float,
    u_g1: float | None,
    u_g2: float | None,
) -> StabilityIntervals:
    """The intervals of Figs. 6-8 for the friction type of ``damping_range``.

    ``u_E`` (eq. 7), ``u_iso`` (the lowest voltage with an isolated equilibrium), ``u_g1``,
    ``u_g2`` (eq. 17; None when absent) [V]. The per-type intervals are empty for an
    unclassified curve.
    """
    ftype = damping_range.friction_type
    las_iso = scan.segments(hopf.margin, hopf.margin_zeros)
    sector = scan.segments(damping_range.slope, damping_range.slope_zeros)
    set_exists: Intervals = ((0.0, u_E),)
    iso_exist: Intervals = ((u_iso, INF),)
    if ftype == "6":
        gas: Intervals = ((0.0, INF),)
        gas_iso: Intervals = ((u_E, INF),)
        gas_set, las_set = set_exists, set_exists
    elif ftype == "7a":
        assert u_g1 is not None and u_g2 is not None
        gas = ((0.0, u_g1), (u_g2, INF))
        gas_iso = ((u_E, u_g1), (u_g2, INF))
        gas_set, las_set = set_exists, set_exists
    elif ftype in ("7c", "8a"):
        gas = ((u_g2, INF),) if u_g2 is not None else ()
        gas_iso = gas
        gas_set = ()
        las_set = set_exists if ftype == "7c" else ()
    else:
        gas, gas_iso, gas_set, las_set = (), (), (), ()
    lyap_set = set_exists if ftype != "unclassified" else ()
    return StabilityIntervals(
        equilibrium_set_exists=set_exists,
        isolated_equilibria_exist=iso_exist,
        gas=gas,
        gas_isolated=gas_iso,
        gas_equilibrium_set=gas_set,
        las_equilibrium_set=las_set,
        lyapunov_stable_equilibrium_set=lyap_set,
        las_isolated=las_iso,
        sector_local_isolated=sector,
    )
