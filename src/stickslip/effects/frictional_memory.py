"""Frictional memory: the Stribeck part sees the lower-disc velocity through a first-order lag
``memory_tau dv_f/dt = omega_l - v_f`` (a friction lag)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .base import Effect, EffectParameter, FloatArray, NonlinearParameter


class FrictionalMemory(Effect):
    """In slip, and at break-away, where a short stick leaves the lagged velocity above 0 and
    the static level below ``T_sl``. A friction lag makes a loop only where the curve is steep,
    an inertia error everywhere."""

    name = "frictional_memory"
    strength = ("time lag of the velocity in the Stribeck part", "s")
    parameters = (EffectParameter("memory_tau", "s", 0.0, "time constant of the velocity lag "
                                  "of the Stribeck part (0: no memory)"),)
    law_fields = ("memory_tau",)
    description = "frictional memory: the friction lags behind the velocity"
    acts_in = ("lower", "breakaway")
    extension_units = {"memory_tau": "s"}
    shared = ("memory_tau",)
    nonlinear = NonlinearParameter("log_tau_m", (0.03, 0.1, 0.3), (0.003, 3.0))

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"memory_tau": strength}, {}

    def stribeck_velocity(self, obs: Any, nl: Mapping[str, float], v: FloatArray) -> FloatArray:
        return obs.lag(v, math.exp(nl["log_tau_m"]))

    def signature(self, fitter: Any, fit: Any) -> tuple[bool, str]:
        tau = fit.value("log_tau_m")
        lo_b, hi_b = self.nonlinear.bounds
        ok = 1.5 * lo_b < tau < hi_b / 1.5
        return ok, f"lag {tau:.3g} s (inside its search range: {'yes' if ok else 'no'})"

    def extension(self, fit: Any) -> dict[str, float]:
        return {"memory_tau": fit.value("log_tau_m"),
                "memory_tau_se": fit.standard_error("log_tau_m")}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        return {"memory_tau": extension["memory_tau"]}
