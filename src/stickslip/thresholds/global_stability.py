"""Where the sector condition (15) holds for every state: ``omega_g1``, ``omega_g2`` of eq. (17)
(Section 4.1.2, Appendix A, Fig. 18).

For ``u_c`` in ``(0, u_g1)`` or beyond ``u_g2 = u(omega_g2)`` the equilibria are globally
asymptotically stable; ``u_g2`` is also the paper's conservative estimate of the voltage of the
fold E, where limit cycling ends (Section 4.2). :func:`global_stability_velocities` finds
``omega_g1 < omega_1`` with ``T_cl(omega_g1) = T_cl(omega_2)`` and ``omega_g2 > omega_2`` with
``T_cl(omega_g2) = T_cl(omega_1)`` (or ``= T_sl`` for the Stribeck type, Fig. 8a;
:mod:`stickslip.thresholds`).
"""

from __future__ import annotations

from .negative_damping import NegativeDamping
from .quantities import Quantity, absent
from .scan import VelocityScan, first_root_above, refine_root


def global_stability_velocities(
    scan: VelocityScan, damping_range: NegativeDamping
) -> tuple[Quantity, Quantity]:
    """``(omega_g1, omega_g2)`` of eq. (17) [rad/s], absent with a reason where they do not
    exist (type 6: not needed; type 7c: no ``omega_g1``; no ``omega_2``: neither)."""
    ftype = damping_range.friction_type
    w1, w2 = damping_range.omega_1.value, damping_range.omega_2.value
    q_w2 = damping_range.omega_2
    desc_g1 = "T_cl(omega_g1) = T_cl(omega_2), omega_g1 < omega_1 (eq. 17, Fig. 18)"
    desc_g2 = "T_cl(omega_g2) = T_cl(omega_1), omega_g2 > omega_2 (eq. 17, Fig. 18)"
    if ftype == "6":
        r = "no negative damping (Fig. 6 type): the sector condition (15) holds for every "
        r += "equilibrium, eq. (17) is not needed"
        return absent("rad/s", desc_g1, r), absent("rad/s", desc_g2, r)
    if w1 is None:
        q_wg1 = absent(
            "rad/s",
            desc_g1,
            "omega_1 absent (negative damping from 0+, Fig. 8a type): there is no rising "
            "part (0, omega_1) on which T_cl(omega) = T_cl(omega_2) could hold",
        )
    elif w2 is None:
        q_wg1 = absent("rad/s", desc_g1, f"omega_2 absent: {q_w2.absent_reason}")
    else:
        level = scan.T(w2)
        if level <= scan.T0:
            q_wg1 = absent(
                "rad/s",
                desc_g1,
                f"min T_cl over the negative-damping range, T_cl(omega_2) = {level:.6g} N m, "
                f"is not above the static level T_sl = T_cl(0+) = {scan.T0:.6g} N m "
                "(min T_cl < T_sl, Fig. 7c type): T_cl > T_cl(omega_2) on (0, omega_1), so "
                "eq. (17) has no solution omega_g1 < omega_1",
            )
        else:

            def f_g1(w: float) -> float:
                return (scan.T0 if w == 0.0 else scan.T(w)) - level

            q_wg1 = Quantity(refine_root(f_g1, 0.0, w1), "rad/s", desc_g1)
    if w2 is None:
        q_wg2 = absent("rad/s", desc_g2, f"omega_2 absent: {q_w2.absent_reason}")
    else:
        level2 = scan.T(w1) if w1 is not None else scan.T0
        if w1 is None:
            desc_g2 = (
                "T_cl(omega_g2) = T_cl(0+) = T_sl, omega_g2 > omega_2 (eq. 17 with the "
                "static level replacing T_cl(omega_1), Fig. 8a type)"
            )
        root = first_root_above(lambda w: scan.T(w) - level2, w2, scan.grid, scan.T_grid - level2)
        q_wg2 = (
            Quantity(root, "rad/s", desc_g2)
            if root is not None
            else absent(
                "rad/s",
                desc_g2,
                f"T_cl stays below T_cl(omega_1) = {level2:.6g} N m for all omega > omega_2",
            )
        )
    return q_wg1, q_wg2
