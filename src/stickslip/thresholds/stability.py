"""Local stability of the isolated equilibria: the linearisation of eq. (1) and criterion
(10)-(11) (Section 4.1.2).

- :func:`jacobian` -- the Jacobian of (1) at ``(alpha_eq, omega_eq, 0)``, including the string
  damping ``c_theta``; its eigenvalues decide local stability;
- :class:`DampingThresholds`, :func:`damping_thresholds` -- ``d_1, d_2, d_3`` and ``d_min`` of
  eq. (11): the Routh-Hurwitz condition of the ``c_theta = 0`` linearisation, so that an
  equilibrium is locally asymptotically stable iff ``dT_cl/domega(omega_eq) > d_min`` (eq. 10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import FloatArray, Parameters
from .scan import slope_function, upper_slope


@dataclass(frozen=True, slots=True)
class DampingThresholds:
    """``d_1, d_2, d_3, d_min`` of eq. (11) [N m s/rad]; ``d_3`` is None when not real."""

    d_1: float
    d_2: float
    d_3: float | None
    d_min: float
    d_3_absent_reason: str | None = None


def damping_thresholds(params: Parameters) -> DampingThresholds:
    """``d_1, d_2, d_3`` and ``d_min = max(d_1, d_2, d_3)`` of eq. (11) [N m s/rad].

    With ``b = b_u + Delta b_u``: ``d_1 = -b J_A / J_u``, ``d_2 = -b`` and ``d_3`` the larger
    root of the Hurwitz condition ``a_2 a_1 > a_0`` of the ``c_theta = 0`` linearisation,
    evaluated without cancellation (:mod:`stickslip.thresholds`). ``d_3`` is None when the
    discriminant of (11) is negative (only possible for ``J_A > J_u``); then
    ``d_min = max(d_1, d_2)``.
    """
    Ju, JA, k = params.J_u, params.J_A, params.k_theta
    b = upper_slope(params)
    d1 = -b * JA / Ju
    d2 = -b
    X = Ju**2 * k
    Y = b**2 * JA
    disc = (X + Y) ** 2 - 4.0 * Ju * JA**2 * k * b**2
    if disc < 0:
        reason = (
            f"the discriminant of eq. (11) is negative ({disc:.6g}), so the Hurwitz condition "
            "a_2 a_1 > a_0 imposes no bound on d_l (possible only for J_A > J_u)"
        )
        return DampingThresholds(d1, d2, None, max(d1, d2), reason)
    d3 = -2.0 * JA**2 * k * b / (X + Y + math.sqrt(disc))
    return DampingThresholds(d1, d2, d3, max(d1, d2, d3))


def jacobian(params: Parameters, omega_eq: float) -> FloatArray:
    """Linearisation of eq. (1) in ``x = [alpha, omega_u, alpha_dot]`` at ``(alpha_eq, omega_eq,
    0)``, ``omega_eq > 0``; for a lower law with internal states that act
    (``periodic_states()``, e.g. a friction memory) ``x`` goes on with those states.

    With ``d_u = dT_cu/domega``, ``d_l = dT_cl/domega`` at ``omega_eq`` and the string damping
    ``c = c_theta`` (torque ``c (omega_l - omega_u) = c alpha_dot`` on the upper disc, its
    negative on the lower)::

        alpha'   = alpha_dot
        omega_u' = (k_theta alpha + c alpha_dot - d_u omega_u) / J_u
        alpha''  = -omega_u' + (-k_theta alpha - c alpha_dot - d_l (omega_u + alpha_dot)) / J_A

    in deviations from the equilibrium. With states ``z``, ``d_l`` is the slope at fixed ``z``
    and ``alpha''`` gains ``-(dT_fl/dz) z / J_A``; ``z' = f(omega_l, z)`` is linearised
    likewise (:func:`_friction_state_slopes`). The Jacobian does not depend on ``u_c`` except
    through ``omega_eq``.
    """
    w = float(omega_eq)
    if not w > 0:
        raise ValueError(f"omega_eq must be > 0 [rad/s], got {omega_eq!r}")
    law = params.lower_friction
    states = law.periodic_states() if law.n_states else ()
    d_u = float(slope_function(params.upper_friction)(w))
    if states:
        d_l, d_lz, g_w, G_z = _friction_state_slopes(law, w, states)
    else:
        d_l = float(slope_function(law)(w))
    Ju, JA, k, c = params.J_u, params.J_A, params.k_theta, params.c_theta
    J = np.array(
        [
            [0.0, 0.0, 1.0],
            [k / Ju, -d_u / Ju, c / Ju],
            [-k / Ju - k / JA, d_u / Ju - d_l / JA, -c / Ju - c / JA - d_l / JA],
        ]
    )
    if not states:
        return J
    n = len(states)
    out = np.zeros((3 + n, 3 + n))
    out[:3, :3] = J
    out[2, 3:] = -d_lz / JA
    out[3:, 1] = out[3:, 2] = g_w  # the states see omega_l = omega_u + alpha_dot
    out[3:, 3:] = G_z
    return out


def _friction_state_slopes(law, omega: float, states: tuple[int, ...]):
    """At steady slip: ``dT_fl/domega_l`` at fixed states, ``dT_fl/dz``, and the state rates'
    derivatives ``df/domega_l`` and ``df/dz``, over the acting ``states`` (central
    differences of the law's slip torque and state rates)."""
    z0 = law.steady_states(omega)
    idx = list(states)

    def torque(w: float, z: FloatArray) -> float:
        return float(law.slip_torque(w, 1, 0.0, z))

    def rates(w: float, z: FloatArray) -> FloatArray:
        return law.state_rates(w, 1, z)[idx]

    def d_domega(f):
        h = 1e-6 * max(omega, 1.0)
        return (f(omega + h, z0) - f(omega - h, z0)) / (2 * h)

    def d_dz(f, j: int):
        h = 1e-6 * max(abs(z0[j]), 1.0)
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        return (f(omega, zp) - f(omega, zm)) / (2 * h)

    d_lz = np.array([d_dz(torque, j) for j in idx])
    G_z = np.column_stack([d_dz(rates, j) for j in idx])
    return float(d_domega(torque)), d_lz, d_domega(rates), G_z
