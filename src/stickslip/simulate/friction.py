"""The friction laws inside the kernel: compiled copies of :mod:`stickslip.model`'s laws.

One branch per ``kernel_kind``. A law's parameters arrive as ``fp[disc, slot]`` (``fp`` the
kernel model's ``fparams``, filled by the law's ``kernel_params()``), each slot named by the
law's field: ``ACV_*`` for :class:`~stickslip.model.AsymmetricCoulombViscous` (eq. 3),
``SV_*`` for :class:`~stickslip.model.StribeckViscous` (eq. 4) and ``ES_*`` for
:class:`~stickslip.model.ExtendedStribeck`, derived from the law's declaration with
:func:`~stickslip.model.kernel_slots` (so a field added to a law moves the packing and the
slots together, and the cache guard of :mod:`.jit` recompiles). The formulas are tested equal
to the model's vectorised ones (``tests/test_simulate.py``). A law's internal states are
``y[z0:z0 + nz]``; for ``ExtendedStribeck`` ``y[z0 + ES_STATE_V_F]`` (the lagged
velocity), ``y[z0 + ES_STATE_Z_D]`` (the dwell-time stiction), ``y[z0 + ES_STATE_D_THETA]``
(the temperature rise) and ``y[z0 + ES_STATE_M_S]`` (a LuGre-type memory of the Stribeck
factor, set to 0 at each break-away by :func:`breakaway_reset`).

Adding a friction law: a class in :mod:`stickslip.model` with a new ``kernel_kind``; here its
slot constants and a branch in :func:`slip_torque`, :func:`static_limits` and
:func:`state_derivative`. The mode logic and the state layout need no change.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import (
    KIND_ASYMMETRIC_COULOMB_VISCOUS,
    KIND_EXTENDED_STRIBECK,
    KIND_STRIBECK_VISCOUS,
    AsymmetricCoulombViscous,
    ExtendedStribeck,
    StribeckViscous,
    kernel_slots,
)
from .jit import kernel_inline

#: The laws the kernel runs, with the prefix of their slot constants.
KERNEL_LAWS = {"ACV_": AsymmetricCoulombViscous, "SV_": StribeckViscous,
               "ES_": ExtendedStribeck}

_ACV = kernel_slots(AsymmetricCoulombViscous)
ACV_T_SU = _ACV["T_su"]
ACV_DT_SU = _ACV["dT_su"]
ACV_B_U = _ACV["b_u"]
ACV_DB_U = _ACV["db_u"]

_SV = kernel_slots(StribeckViscous)
SV_T_SL = _SV["T_sl"]
SV_T_CL = _SV["T_cl"]
SV_OMEGA_SL = _SV["omega_sl"]
SV_DELTA_SL = _SV["delta_sl"]
SV_B_L = _SV["b_l"]

_ES = kernel_slots(ExtendedStribeck)
ES_T_SL = _ES["T_sl"]
ES_T_CL = _ES["T_cl"]
ES_OMEGA_SL = _ES["omega_sl"]
ES_DELTA_SL = _ES["delta_sl"]
ES_B_L = _ES["b_l"]
ES_RIPPLE = _ES["ripple"]
ES_RIPPLE_PHASE = _ES["ripple_phase"]
ES_RIPPLE_ORDER = _ES["ripple_order"]
ES_MEMORY_TAU = _ES["memory_tau"]
ES_MEMORY_SLIP = _ES["memory_slip"]
ES_DWELL_GAIN = _ES["dwell_gain"]
ES_DWELL_TAU = _ES["dwell_tau"]
ES_DWELL_RESET_TAU = _ES["dwell_reset_tau"]
ES_THERMAL_BETA = _ES["thermal_beta"]
ES_THERMAL_C = _ES["thermal_C"]
ES_THERMAL_H = _ES["thermal_h"]
ES_B_Q = _ES["b_q"]
#: ExtendedStribeck's internal states, ``z = [v_f, z_d, dTheta, m_s]``.
ES_STATE_V_F, ES_STATE_Z_D, ES_STATE_D_THETA, ES_STATE_M_S = 0, 1, 2, 3


@kernel_inline
def slip_torque(kind, fp, disc, omega, direction, theta, y, z0):
    """Friction torque [N m] while slipping in ``direction``, continued smoothly through 0.

    ``fp[disc]`` holds the law's parameters, ``y[z0:]`` its internal states (if any),
    ``theta`` [rad] is the disc's angle.
    """
    s = float(direction)
    if kind == KIND_ASYMMETRIC_COULOMB_VISCOUS:  # eq. (3)
        return (s * (fp[disc, ACV_T_SU] + fp[disc, ACV_DT_SU] * s)
                + (fp[disc, ACV_B_U] + fp[disc, ACV_DB_U] * s) * omega)
    if kind == KIND_STRIBECK_VISCOUS:  # eq. (4)
        x = abs(omega) / fp[disc, SV_OMEGA_SL]
        decay = math.exp(-math.exp(fp[disc, SV_DELTA_SL] * math.log(x))) if x > 0.0 else 1.0
        return (s * (fp[disc, SV_T_CL] + (fp[disc, SV_T_SL] - fp[disc, SV_T_CL]) * decay)
                + fp[disc, SV_B_L] * omega)
    if kind == KIND_EXTENDED_STRIBECK:
        g, level, b = extended_parts(fp, disc, omega, theta, y, z0)
        return g * s * level + b * omega + fp[disc, ES_B_Q] * omega * abs(omega)
    return np.nan


@kernel_inline
def extended_parts(fp, disc, omega, theta, y, z0):
    """Ripple factor ``g``, Stribeck level and viscous coefficient ``b_l'`` of
    ``ExtendedStribeck`` (its docstring has the formulas)."""
    g = 1.0 + fp[disc, ES_RIPPLE] * math.cos(fp[disc, ES_RIPPLE_ORDER] * theta
                                             + fp[disc, ES_RIPPLE_PHASE])
    visc = math.exp(-fp[disc, ES_THERMAL_BETA] * y[z0 + ES_STATE_D_THETA])
    if fp[disc, ES_MEMORY_SLIP] > 0.0:
        decay = 1.0 + y[z0 + ES_STATE_M_S]
    else:
        v = y[z0 + ES_STATE_V_F] if fp[disc, ES_MEMORY_TAU] > 0.0 else omega
        decay = stribeck_factor(fp, disc, v, visc)
    z_d = y[z0 + ES_STATE_Z_D]
    level = fp[disc, ES_T_CL] + (fp[disc, ES_T_SL] + z_d - fp[disc, ES_T_CL]) * decay
    return g, level, fp[disc, ES_B_L] * visc


@kernel_inline
def stribeck_factor(fp, disc, v, visc):
    """``exp(-|v / omega_sl'|^delta_sl)`` of ``ExtendedStribeck`` (``omega_sl' = omega_sl /
    visc``)."""
    x = abs(v) / (fp[disc, ES_OMEGA_SL] / visc)
    return math.exp(-math.exp(fp[disc, ES_DELTA_SL] * math.log(x))) if x > 0.0 else 1.0


@kernel_inline
def breakaway_reset(kind, fp, disc, y, z0):
    """At a break-away: a LuGre-type memory starts from the static level (``m_s = 0``)."""
    if kind == KIND_EXTENDED_STRIBECK and fp[disc, ES_MEMORY_SLIP] > 0.0:
        y[z0 + ES_STATE_M_S] = 0.0


@kernel_inline
def static_limits(kind, fp, disc, theta, y, z0):
    """Static interval ``(-T_c(0-), T_c(0+))`` [N m] (eq. 2)."""
    if kind == KIND_ASYMMETRIC_COULOMB_VISCOUS:
        return (-(fp[disc, ACV_T_SU] - fp[disc, ACV_DT_SU]),
                fp[disc, ACV_T_SU] + fp[disc, ACV_DT_SU])
    if kind == KIND_STRIBECK_VISCOUS:
        return -fp[disc, SV_T_SL], fp[disc, SV_T_SL]
    if kind == KIND_EXTENDED_STRIBECK:
        g, level, _ = extended_parts(fp, disc, 0.0, theta, y, z0)
        if fp[disc, ES_MEMORY_SLIP] > 0.0:  # a LuGre-type state breaks away from the static
            level = fp[disc, ES_T_SL] + y[z0 + ES_STATE_Z_D]  # level, whatever m_s is now
        return -g * level, g * level
    return np.nan, np.nan


@kernel_inline
def state_derivative(kind, fp, disc, omega, mode, theta, y, z0, nz, out, row):
    """Time derivative of a law's internal states into ``out[row, z0:z0 + nz]``."""
    if kind == KIND_EXTENDED_STRIBECK:
        v_f, z_d, d_theta = z0 + ES_STATE_V_F, z0 + ES_STATE_Z_D, z0 + ES_STATE_D_THETA
        tau_m = fp[disc, ES_MEMORY_TAU]
        out[row, v_f] = (omega - y[v_f]) / tau_m if tau_m > 0.0 else 0.0
        if mode == 0:
            out[row, z_d] = (fp[disc, ES_DWELL_GAIN] - y[z_d]) / fp[disc, ES_DWELL_TAU]
            power = 0.0
        else:
            out[row, z_d] = -y[z_d] / fp[disc, ES_DWELL_RESET_TAU]
            power = slip_torque(kind, fp, disc, omega, mode, theta, y, z0) * omega
        out[row, d_theta] = (power - fp[disc, ES_THERMAL_H] * y[d_theta]) / fp[disc, ES_THERMAL_C]
        m_s = z0 + ES_STATE_M_S
        out[row, m_s] = 0.0
        slip = fp[disc, ES_MEMORY_SLIP]
        if slip > 0.0 and mode != 0:
            visc = math.exp(-fp[disc, ES_THERMAL_BETA] * y[d_theta])
            decay = stribeck_factor(fp, disc, omega, visc)
            steady = fp[disc, ES_T_CL] + (fp[disc, ES_T_SL] + y[z_d] - fp[disc, ES_T_CL]) * decay
            out[row, m_s] = (fp[disc, ES_T_SL] / slip * abs(omega) / steady
                             * (decay - 1.0 - y[m_s]))
        return
    for i in range(nz):
        out[row, z0 + i] = 0.0
