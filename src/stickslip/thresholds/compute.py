"""All thresholds of one parameter set: :func:`compute_thresholds`, assembling the pieces of
:mod:`stickslip.thresholds` into a :class:`~stickslip.thresholds.result.Thresholds`;
:func:`classify_friction`.

In order: the velocity scan, ``d_1..d_min`` (eq. 11), the negative-damping range and the
friction type (eq. 18, Figs. 6-8), the Hopf points (eq. 16), the bounds of global stability
(eq. 17), their voltages ``u(omega)`` (eqs. 16, 17, 20), uniqueness (after eq. 7), the notes,
the voltage intervals.
"""

from __future__ import annotations

from ..model import Parameters
from .equilibria import min_friction_sum, uniqueness_of
from .global_stability import global_stability_velocities
from .hopf import hopf_velocities
from .intervals import stability_intervals
from .negative_damping import FRICTION_TYPES, negative_damping
from .quantities import Quantity, absent
from .result import Thresholds
from .scan import VelocityScan
from .stability import DampingThresholds, damping_thresholds


def _damping_quantities(dmp: DampingThresholds) -> dict[str, Quantity]:
    """``d_1, d_2, d_3, d_min`` of eq. (11) as quantities."""
    unit_d = "N m s/rad"
    desc_d3 = "d_3, larger root of the Hurwitz condition a_2 a_1 = a_0, eq. (11)"
    return {
        "d_1": Quantity(dmp.d_1, unit_d, "d_1 = -(b_u + Delta b_u) J_A / J_u, eq. (11)"),
        "d_2": Quantity(dmp.d_2, unit_d, "d_2 = -(b_u + Delta b_u), eq. (11)"),
        "d_3": (
            Quantity(dmp.d_3, unit_d, desc_d3)
            if dmp.d_3 is not None
            else absent(unit_d, desc_d3, str(dmp.d_3_absent_reason))
        ),
        "d_min": Quantity(
            dmp.d_min,
            unit_d,
            "d_min = max(d_1, d_2, d_3): isolated equilibria are locally asymptotically stable "
            "iff dT_cl/domega(omega_eq) > d_min, eq. (10) (derived for c_theta = 0)",
        ),
    }


#: ``(voltage, velocity, description)`` of the voltages ``u(omega)`` of the velocity thresholds.
_VOLTAGES = (
    ("u_1", "omega_1", "u_1 = u(omega_1) = (T_cu + T_cl)(omega_1) / k_m, eq. (20)"),
    ("u_2", "omega_2", "u_2 = u(omega_2), eq. (20)"),
    ("u_h1", "omega_h1", "u_h1 = u(omega_h1), first Hopf bifurcation, eq. (16)"),
    ("u_h2", "omega_h2", "u_h2 = u(omega_h2), second Hopf bifurcation, eq. (16)"),
    ("u_g1", "omega_g1", "u_g1 = u(omega_g1), eq. (17)"),
    (
        "u_g2",
        "omega_g2",
        "u_g2 = u(omega_g2), eq. (17): isolated equilibria are globally asymptotically stable "
        "beyond it",
    ),
)


def _voltage_quantities(scan: VelocityScan, velocities: dict[str, Quantity]) -> dict[str, Quantity]:
    """``u(omega)`` (eqs. 16, 17, 20) of each velocity threshold; absent where it is."""
    out = {}
    for key, name, desc in _VOLTAGES:
        q = velocities[name]
        if q.value is None:
            out[key] = absent("V", desc, f"{name} absent: {q.absent_reason}")
        else:
            out[key] = Quantity(scan.u(q.value), "V", desc)
    return out


def compute_thresholds(params: Parameters, *, omega_max: float | None = None) -> Thresholds:
    """All thresholds of Section 4.1 and Appendix A for ``params`` (positive ``u_c``).

    Parameters
    ----------
    params : Parameters
        The parameter set (e.g. :data:`stickslip.model.NOMINAL`, Table 1).
    omega_max : float, optional
        Upper end of the velocity scan [rad/s] (:mod:`stickslip.thresholds`).

    Returns
    -------
    Thresholds
        ``u_E`` (eq. 7); ``omega_1, omega_2`` (eq. 18) and ``u_1, u_2`` (eq. 20);
        ``omega_h1, omega_h2`` and ``u_h1, u_h2`` (eq. 16); ``omega_g1, omega_g2`` and
        ``u_g1, u_g2`` (eq. 17); ``d_1..d_3, d_min`` (eq. 11); the friction type (Figs. 6-8);
        uniqueness (after eq. 7); the stability intervals (Figs. 6-8, Appendix A).
    """
    scan = VelocityScan(params, omega_max)
    dmp = damping_thresholds(params)
    km = params.k_m
    uE = scan.S0 / km
    notes: list[str] = []

    ndr = negative_damping(scan)
    if ndr.friction_type == "unclassified":
        notes.append(
            f"dT_cl/domega has the sign pattern {ndr.sign_pattern} on the scan, which matches "
            "none of Figs. 6-8: only the first negative-damping range is analysed and the "
            "per-type intervals (GAS, equilibrium set) are left empty"
        )
    hopf = hopf_velocities(scan, dmp.d_min)
    q_wg1, q_wg2 = global_stability_velocities(scan, ndr)
    velocities = {
        "omega_1": ndr.omega_1,
        "omega_2": ndr.omega_2,
        "omega_h1": hopf.omega_h1,
        "omega_h2": hopf.omega_h2,
        "omega_g1": q_wg1,
        "omega_g2": q_wg2,
    }
    voltages = _voltage_quantities(scan, velocities)
    q_uE = Quantity(
        uE,
        "V",
        "u_E = (T_su + Delta T_su + T_sl) / k_m, eq. (7): equilibrium set for u_c <= u_E, "
        "isolated equilibria above",
    )

    uniq = uniqueness_of(scan)
    if not uniq.holds:
        notes.append(
            "the uniqueness condition after eq. (7) fails (margin "
            f"{uniq.margin:.6g} N m s/rad at omega = {uniq.omega_worst:.6g} rad/s): eq. (6) may "
            "have several roots and the voltage intervals, computed as images of velocity "
            "intervals under u(omega), may overlap"
        )
    if params.c_theta != 0.0:
        notes.append(
            f"c_theta = {params.c_theta} N m s/rad != 0: eq. (11), the Hopf points (16) and the "
            "criterion intervals are derived for c_theta = 0; use the eigenvalues of "
            "equilibrium()/equilibrium_branch() instead"
        )
    intervals = stability_intervals(
        scan,
        ndr,
        hopf,
        u_E=uE,
        u_iso=min_friction_sum(scan) / km,
        u_g1=voltages["u_g1"].value,
        u_g2=voltages["u_g2"].value,
    )
    return Thresholds(
        params=params,
        friction_type=ndr.friction_type,
        friction_type_description=FRICTION_TYPES[ndr.friction_type],
        u_E=q_uE,
        T_cl_omega_1=ndr.T_cl_omega_1,
        T_cl_omega_2=ndr.T_cl_omega_2,
        **velocities,
        **voltages,
        **_damping_quantities(dmp),
        uniqueness=uniq,
        intervals=intervals,
        omega_scan=(scan.lo, scan.hi),
        notes=tuple(notes),
    )


def classify_friction(params: Parameters, *, omega_max: float | None = None) -> str:
    """Friction type of ``T_cl`` per the paper: ``"6"``, ``"7a"``, ``"7c"``, ``"8a"`` or
    ``"unclassified"`` (see :data:`~stickslip.thresholds.FRICTION_TYPES` and
    :mod:`stickslip.thresholds`)."""
    return compute_thresholds(params, omega_max=omega_max).friction_type
