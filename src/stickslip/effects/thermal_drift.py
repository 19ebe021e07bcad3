"""Thermal drift: the oil warms with the lower disc's friction power and its friction drifts
with the temperature."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import Constraint, Effect, EffectParameter, FloatArray, NonlinearParameter


class ThermalDrift(Effect):
    """The virtual set-up: ``C dTheta/dt = T_fl omega_l - h dTheta`` (C = 30 J/K, h = 0.05 W/K,
    a 10 min time constant); viscous friction falls as ``exp(-strength dTheta)``, the Stribeck
    velocity rises as ``exp(+strength dTheta)``, over a run and across runs. The candidate
    takes the friction power low-passed over the condition's timeline (``started_at``; pauses
    cool), ``Theta`` normalised to mean 1, and fits changes of ``b_l``, ``T_cl``, the Stribeck
    velocity and the static level proportional to ``Theta``, or (order 2, where the held-out
    gain supports it: friction is not linear in the oil's temperature, a viscosity falls
    exponentially) to ``Theta`` and ``Theta^2``. A fitted drift is not a field of the law but
    a law per heat level (``stickslip.discrepancy.SimulationModel.thermal``:
    :attr:`drift_fields`)."""

    name = "thermal_drift"
    strength = ("viscosity drop per kelvin of oil warming", "1/K")
    parameters = (
        EffectParameter("thermal_beta", "1/K", 0.0, "viscosity drop per kelvin of warming"),
        EffectParameter("thermal_C", "J/K", 1.0, "heat capacity of the oil"),
        EffectParameter("thermal_h", "W/K", 0.0, "heat transfer to the surroundings"),
    )
    law_fields = ("thermal_beta", "thermal_C", "thermal_h")
    description = "friction that drifts as the oil warms with the dissipated power"
    acts_in = ("lower", "breakaway")
    extension_units = {"thermal_tau": "s", "d_b_l": "N m s/rad", "d_T_cl": "N m",
                       "d_log_omega_sl": "-", "d_T_static": "N m", "d2_b_l": "N m s/rad",
                       "d2_T_cl": "N m", "d2_log_omega_sl": "-", "d2_T_static": "N m",
                       "thermal_order": "-"}
    orders = (1, 2)
    shared = ("thermal_tau",)
    nonlinear = NonlinearParameter("log_tau_th", (300.0, 3000.0), (30.0, 1e6))
    #: The fitted changes per unit heat (``d_``) and per unit heat squared (``d2_``, order 2)
    #: that the simulated model's law takes at each heat.
    drift_fields = ("d_b_l", "d_T_cl", "d_log_omega_sl", "d2_b_l", "d2_T_cl", "d2_log_omega_sl")
    drift_tau = "thermal_tau"

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"thermal_beta": strength, "thermal_C": 30.0, "thermal_h": 0.05}, {}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any, order: int = 1) -> None:
        if ref is None:
            return
        lo = obs.lower
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        for prefix, power in (("d", heat), ("d2", heat**2))[:order]:
            cols["lower"][f"{prefix}_b_l"] = lo.integral(power * obs.omega_l)
            cols["lower"][f"{prefix}_T_cl"] = lo.direction * lo.integral(power)
            cols["lower"][f"{prefix}_log_omega_sl"] = lo.direction * lo.integral(
                power * ref.dS_dlog_omega)
            cols["breakaway"][f"{prefix}_T_static"] = power[obs.breakaway_sample]

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any, order: int = 1
                    ) -> list[Constraint]:
        """``b_l`` and ``T_cl`` non-negative over the range of heat the data saw (at its ends,
        and with the quadratic term at nine levels across it)."""
        if ref is None:
            return []
        out: list[Constraint] = []
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        if not heat.size:
            return out
        levels = np.linspace(float(np.min(heat)), float(np.max(heat)), 2 if order == 1 else 9)
        for h in map(float, levels):
            for n in ("b_l", "T_cl"):
                out.append(({n: 1.0, f"d_{n}": h, **({f"d2_{n}": h * h} if order > 1 else {})},
                            0.0))
        return out

    def extension(self, fit: Any) -> dict[str, float]:
        """The heat's time constant and the changes per unit heat (``d_``) and per unit heat
        squared (``d2_``, with ``thermal_order`` 2), with standard errors."""
        order = 2 if "d2_b_l" in fit.names else 1
        p = {"thermal_tau": fit.value("log_tau_th"),
             "thermal_tau_se": fit.standard_error("log_tau_th")}
        for prefix in ("d", "d2")[:order]:
            for n in ("b_l", "T_cl", "log_omega_sl", "T_static"):
                name = f"{prefix}_{n}"
                p[name], p[name + "_se"] = fit.value(name), fit.standard_error(name)
        return {**p, "thermal_order": float(order)}
