"""The negative-damping range of the lower friction curve and the friction type (Section 4.1.2,
eq. 18, Figs. 6-8).

- :func:`negative_damping` -- the sign pattern of ``dT_cl/domega`` over the scan, the friction
  type it gives (:data:`FRICTION_TYPES`), the ends ``omega_1``, ``omega_2`` of the first
  negative-damping range (eq. 18) and the extrema ``T_cl(omega_1)``, ``T_cl(omega_2)`` of the
  curve that decide between Figs. 7a and 7c;
- :class:`NegativeDamping` -- what it finds, with the signed slope on the grid and its zeros
  (the velocity intervals of Lyapunov-based local stability, eqs. 19, 21).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model import FloatArray
from .quantities import Quantity, absent
from .scan import VelocityScan, crossings, denoise, first_crossings, sign_runs

FRICTION_TYPES: dict[str, str] = {
    "6": "monotonically non-decreasing T_cl, no negative damping (Fig. 6)",
    "7a": "humped: negative damping on (omega_1, omega_2), min T_cl = T_cl(omega_2) > T_sl "
    "(Fig. 7a)",
    "7c": "humped: negative damping on (omega_1, omega_2), min T_cl = T_cl(omega_2) <= T_sl "
    "(Fig. 7c)",
    "8a": "Stribeck: negative damping from omega = 0+, positive damping only at high velocity "
    "(Fig. 8a)",
    "unclassified": "the sign pattern of dT_cl/domega matches none of Figs. 6-8",
}


@dataclass(frozen=True, slots=True)
class NegativeDamping:
    """The negative-damping range of ``T_cl`` and the friction type.

    Attributes
    ----------
    friction_type : str
        A key of :data:`FRICTION_TYPES`.
    sign_pattern : tuple of int
        Signs of ``dT_cl/domega`` over the scan (zeros dropped, repeats merged).
    omega_1, omega_2 : Quantity
        Start and end of the first negative-damping range [rad/s] (eq. 18).
    T_cl_omega_1, T_cl_omega_2 : Quantity
        ``T_cl`` at them [N m].
    slope : ndarray
        ``dT_cl/domega`` on the grid, rounding noise set to 0 [N m s/rad].
    slope_zeros : list of (float, int)
        Its sign changes ``(omega [rad/s], +1 up / -1 down)``.
    """

    friction_type: str
    sign_pattern: tuple[int, ...]
    omega_1: Quantity
    omega_2: Quantity
    T_cl_omega_1: Quantity
    T_cl_omega_2: Quantity
    slope: FloatArray
    slope_zeros: list[tuple[float, int]]


def _friction_type(scan: VelocityScan, runs: tuple[int, ...], w2: float | None) -> str:
    if runs in ((), (1,)):
        return "6"
    if runs == (1, -1, 1):
        assert w2 is not None
        return "7a" if scan.T(w2) > scan.T0 else "7c"
    if runs in ((-1, 1), (-1,)):
        return "8a"
    return "unclassified"


def negative_damping(scan: VelocityScan) -> NegativeDamping:
    """Friction type (Figs. 6-8), ``omega_1``, ``omega_2`` (eq. 18) and ``T_cl`` at them, from
    the sign pattern of ``dT_cl/domega`` (:mod:`stickslip.thresholds`)."""
    dT_signed = denoise(scan.dT_grid, scan.noise)
    runs = sign_runs(dT_signed)
    zero_x = crossings(scan.slope, scan.grid, dT_signed)
    w1, w2 = first_crossings(runs, zero_x)
    ftype = _friction_type(scan, runs, w2)

    desc_w1 = "start of the negative-damping range, dT_cl/domega = 0 (eq. 18), Fig. 18"
    desc_w2 = "end of the negative-damping range, dT_cl/domega = 0 (eq. 18), Fig. 18"
    if ftype == "6":
        r = "dT_cl/domega >= 0 for all omega > 0 (no negative damping, Fig. 6 type): eq. (18) "
        r += "has no root"
        q_w1 = absent("rad/s", desc_w1, r)
        q_w2 = absent("rad/s", desc_w2, r)
    else:
        if w1 is not None:
            q_w1 = Quantity(w1, "rad/s", desc_w1)
        else:
            q_w1 = absent(
                "rad/s",
                desc_w1,
                "dT_cl/domega < 0 already at omega -> 0+ (slope "
                f"{scan.dT_grid[0]:.6g} N m s/rad at omega = {scan.lo:.3g} rad/s; negative "
                "damping from 0+, Fig. 8a type): T_cl has no local maximum at omega > 0",
            )
        if w2 is not None:
            q_w2 = Quantity(w2, "rad/s", desc_w2)
        else:
            q_w2 = absent(
                "rad/s",
                desc_w2,
                "dT_cl/domega does not become positive again up to omega_hi = "
                f"{scan.hi:.6g} rad/s (no positive damping at high velocity, e.g. b_l = 0): the "
                "negative-damping range does not end",
            )

    desc_tmax = "T_cl(omega_1), local maximum of the lower friction curve"
    desc_tmin = "T_cl(omega_2), min of T_cl over the negative-damping range (Figs. 7a/7c)"
    q_tmax = (
        Quantity(scan.T(w1), "N m", desc_tmax)
        if w1 is not None
        else absent("N m", desc_tmax, f"omega_1 absent: {q_w1.absent_reason}")
    )
    q_tmin = (
        Quantity(scan.T(w2), "N m", desc_tmin)
        if w2 is not None
        else absent("N m", desc_tmin, f"omega_2 absent: {q_w2.absent_reason}")
    )
    return NegativeDamping(
        friction_type=ftype,
        sign_pattern=runs,
        omega_1=q_w1,
        omega_2=q_w2,
        T_cl_omega_1=q_tmax,
        T_cl_omega_2=q_tmin,
        slope=dT_signed,
        slope_zeros=zero_x,
    )
