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
    velocity and the static level proportional to ``Theta``. A fitted drift is not a field of
    the law but a law per heat level (``stickslip.discrepancy.SimulationModel.thermal``:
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
                       "d_log_omega_sl": "-", "d_T_static": "N m"}
    shared = ("thermal_tau",)
    nonlinear = NonlinearParameter("log_tau_th", (300.0, 3000.0), (30.0, 1e6))
    #: The fitted changes per unit heat that the simulated model's law takes at each heat.
    drift_fields = ("d_b_l", "d_T_cl", "d_log_omega_sl")
    drift_tau = "thermal_tau"

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"thermal_beta": strength, "thermal_C": 30.0, "thermal_h": 0.05}, {}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any) -> None:
        if ref is None:
            return
        lo = obs.lower
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        cols["lower"]["d_b_l"] = lo.integral(heat * obs.omega_l)
        cols["lower"]["d_T_cl"] = lo.direction * lo.integral(heat)
        cols["lower"]["d_log_omega_sl"] = lo.direction * lo.integral(heat * ref.dS_dlog_omega)
        cols["breakaway"]["d_T_static"] = heat[obs.breakaway_sample]

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any) -> list[Constraint]:
        """``b_l`` and ``T_cl`` non-negative over the range of heat the data saw."""
        if ref is None:
            return []
        out: list[Constraint] = []
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        for h in (float(np.min(heat)), float(np.max(heat))) if heat.size else ():
            out += [({"b_l": 1.0, "d_b_l": h}, 0.0), ({"T_cl": 1.0, "d_T_cl": h}, 0.0)]
        return out

    def extension(self, fit: Any) -> dict[str, float]:
        p = {"thermal_tau": fit.value("log_tau_th"),
             "thermal_tau_se": fit.standard_error("log_tau_th")}
        for n in ("d_b_l", "d_T_cl", "d_log_omega_sl", "d_T_static"):
            p[n], p[n + "_se"] = fit.value(n), fit.standard_error(n)
        return p
