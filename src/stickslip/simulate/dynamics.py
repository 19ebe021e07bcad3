"""The equations of motion inside the kernel, eq. (1) in the current modes.

While disc ``d`` slips in mode ``m = +-1`` its friction is the slip branch of its law
(:func:`.friction.slip_torque`); while it sticks (``m = 0``) its acceleration is exactly 0 and
its friction is the *required* static torque, the torque that keeps it at rest::

    upper:  T_req_u = k_m u + k_theta alpha + c_theta (omega_l - omega_u)
    lower:  T_req_l =       - k_theta alpha - c_theta (omega_l - omega_u)

which must lie in its static interval (eq. 2) for the disc to stay stuck (:mod:`.modes`).
``laws``, ``params`` are the arrays of a :class:`.layout.KernelModel`, ``y`` a state vector
(layout in :mod:`.layout`), ``mode[disc]`` the discs' modes, ``u`` [V] the voltage.
"""

from __future__ import annotations

from .friction import slip_torque, state_derivative, static_limits
from .jit import kernel, kernel_inline
from .layout import (
    ALPHA,
    LAW_KIND,
    LAW_N_STATES,
    LAW_Z_OFFSET,
    LOWER,
    MECH,
    MECH_C_THETA,
    MECH_J_A,
    MECH_J_U,
    MECH_K_M,
    MECH_K_THETA,
    OMEGA_L,
    OMEGA_U,
    THETA_U,
    UPPER,
)


@kernel_inline
def rhs(laws, params, y, u, mode, out, row):
    """``dy/dt`` in the current modes, written to ``out[row]``."""
    J_u, J_A, k_theta = params[MECH, MECH_J_U], params[MECH, MECH_J_A], params[MECH, MECH_K_THETA]
    k_m, c_theta = params[MECH, MECH_K_M], params[MECH, MECH_C_THETA]
    mode_u, mode_l = mode[UPPER], mode[LOWER]
    alpha, omega_u, omega_l, theta_u = y[ALPHA], y[OMEGA_U], y[OMEGA_L], y[THETA_U]
    theta_l = theta_u + alpha
    coupling = k_theta * alpha + c_theta * (omega_l - omega_u)  # string torque on the upper disc
    T_fu = 0.0
    T_fl = 0.0
    if mode_u == 0:
        out[row, OMEGA_U] = 0.0
    else:
        T_fu = slip_torque(laws[UPPER, LAW_KIND], params, UPPER, omega_u, mode_u, theta_u, y,
                           laws[UPPER, LAW_Z_OFFSET])
        out[row, OMEGA_U] = (k_m * u + coupling - T_fu) / J_u
    if mode_l == 0:
        out[row, OMEGA_L] = 0.0
    else:
        T_fl = slip_torque(laws[LOWER, LAW_KIND], params, LOWER, omega_l, mode_l, theta_l, y,
                           laws[LOWER, LAW_Z_OFFSET])
        out[row, OMEGA_L] = (-coupling - T_fl) / J_A
    out[row, ALPHA] = omega_l - omega_u
    out[row, THETA_U] = omega_u
    state_derivative(laws[UPPER, LAW_KIND], params, UPPER, omega_u, mode_u, theta_u, y,
                     laws[UPPER, LAW_Z_OFFSET], laws[UPPER, LAW_N_STATES], out, row)
    state_derivative(laws[LOWER, LAW_KIND], params, LOWER, omega_l, mode_l, theta_l, y,
                     laws[LOWER, LAW_Z_OFFSET], laws[LOWER, LAW_N_STATES], out, row)
    n = y.shape[0]
    out[row, n - 2] = k_m * u * omega_u  # W_motor
    out[row, n - 1] = T_fu * omega_u + T_fl * omega_l + c_theta * (omega_l - omega_u) ** 2


@kernel
def rate(laws, params, y, u, mode, out, row):
    """:func:`rhs` compiled once, for the calls off the hot path (restarts, the ends of
    truncated steps, probes): a copy of :func:`rhs` inlined at each would multiply numba's
    compile time. The hot path (the stages of a step) inlines :func:`rhs`."""
    rhs(laws, params, y, u, mode, out, row)


@kernel_inline
def required_torque(params, disc, y, u):
    """Torque [N m] static friction must supply to keep ``disc`` at rest."""
    coupling = (params[MECH, MECH_K_THETA] * y[ALPHA]
                + params[MECH, MECH_C_THETA] * (y[OMEGA_L] - y[OMEGA_U]))
    if disc == UPPER:
        return params[MECH, MECH_K_M] * u + coupling
    return -coupling


@kernel_inline
def disc_static_limits(laws, params, disc, y):
    """Static interval of ``disc``'s law at the state ``y`` (its angle and friction states)."""
    theta = y[THETA_U] if disc == UPPER else y[THETA_U] + y[ALPHA]
    return static_limits(laws[disc, LAW_KIND], params, disc, theta, y, laws[disc, LAW_Z_OFFSET])
