"""The Hopf points of the isolated equilibria by criterion (10): where ``dT_cl/domega`` crosses
``d_min`` (eq. 16, Section 4.1.2).

- :func:`hopf_velocities` -- ``omega_h1`` (the slope falls through ``d_min``) and ``omega_h2``
  (it rises through ``d_min`` again), as :class:`HopfVelocities`, with the signed margin
  ``dT_cl/domega - d_min`` on the grid and its zeros (the velocity intervals where the
  criterion holds). Their voltages ``u_h1``, ``u_h2`` are ``u(omega_h1)``, ``u(omega_h2)``.

The continuation (:func:`stickslip.continuation.hopf_points`) finds the Hopf points of the
eigenvalues instead, which include ``c_theta``; for ``c_theta = 0`` the two agree to the
root finding's tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model import FloatArray
from .quantities import Quantity, absent
from .scan import VelocityScan, crossings, denoise, first_crossings, sign_runs


@dataclass(frozen=True, slots=True)
class HopfVelocities:
    """``omega_h1``, ``omega_h2`` of eq. (16) [rad/s], and where criterion (10) holds.

    ``margin`` is ``dT_cl/domega - d_min`` on the grid, rounding noise set to 0
    [N m s/rad]; ``margin_zeros`` its sign changes ``(omega [rad/s], +1 up / -1 down)``.
    """

    omega_h1: Quantity
    omega_h2: Quantity
    margin: FloatArray
    margin_zeros: list[tuple[float, int]]


def hopf_velocities(scan: VelocityScan, d_min: float) -> HopfVelocities:
    """``omega_h1``, ``omega_h2``: the first fall of ``dT_cl/domega`` through ``d_min`` and the
    first rise after it (or after ``0+`` if the slope starts below ``d_min``), eq. (16)."""
    g_grid = denoise(scan.dT_grid - d_min, scan.noise)
    h_x = crossings(lambda w: scan.slope(w) - d_min, scan.grid, g_grid)
    h_runs = sign_runs(g_grid)
    wh1, wh2 = first_crossings(h_runs, h_x)
    desc_h1 = "first Hopf point: dT_cl/domega falls through d_min (eqs. 10, 16)"
    desc_h2 = "second Hopf point: dT_cl/domega rises through d_min (eqs. 10, 16)"
    if h_runs in ((), (1,)):
        r = (
            f"dT_cl/domega > d_min = {d_min:.6g} N m s/rad for all omega > 0: criterion (10) "
            "holds on the whole branch, no Hopf point"
        )
        q_wh1 = absent("rad/s", desc_h1, r)
        q_wh2 = absent("rad/s", desc_h2, r)
    else:
        q_wh1 = (
            Quantity(wh1, "rad/s", desc_h1)
            if wh1 is not None
            else absent(
                "rad/s",
                desc_h1,
                f"dT_cl/domega < d_min = {d_min:.6g} N m s/rad already at omega -> 0+: the "
                "isolated equilibria are unstable from u_E on",
            )
        )
        q_wh2 = (
            Quantity(wh2, "rad/s", desc_h2)
            if wh2 is not None
            else absent(
                "rad/s",
                desc_h2,
                f"dT_cl/domega does not rise above d_min = {d_min:.6g} N m s/rad again up to "
                f"omega_hi = {scan.hi:.6g} rad/s (no positive damping at high velocity)",
            )
        )
    return HopfVelocities(omega_h1=q_wh1, omega_h2=q_wh2, margin=g_grid, margin_zeros=h_x)
