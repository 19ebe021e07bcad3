"""Frictional memory in two forms, the one of the larger held-out gain kept:

- ``lag``: the Stribeck part sees the lower-disc velocity through a first-order lag in time,
  ``memory_tau dv_f/dt = omega_l - v_f`` (a friction lag);
- ``slip``: a LuGre-type state, the Stribeck factor relaxing to its steady value over a slip
  angle ``memory_slip`` (:class:`stickslip.model.ExtendedStribeck` has the law): its memory
  fades with the distance slid, not with time, and each break-away starts from the static
  level.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import Effect, EffectParameter, FloatArray, NonlinearParameter

#: The forms (:attr:`FrictionalMemory.forms`).
LAG, SLIP = "lag", "slip"
#: Where the steady level of the slip form's rate is nearly 0 (no Coulomb level at high
#: speed), it is taken as at least this fraction of ``T_sl``: the rate stays finite.
MIN_LEVEL = 0.05


class FrictionalMemory(Effect):
    """In slip, and at break-away, where a short stick leaves the lagged velocity above 0 and
    the static level below ``T_sl`` (the ``lag`` form; the ``slip`` form breaks away at
    ``T_sl``). Either makes a loop only where the curve is steep, an inertia error
    everywhere. The two differ in how the memory fades: the lag's over a time, at any speed
    and while stuck; the slip form's over an angle slid, so in time ``memory_slip G / (T_sl
    |omega_l|)``, long at low speed."""

    name = "frictional_memory"
    strength = ("time lag of the velocity in the Stribeck part", "s")
    slip_strength = ("slip angle over which the Stribeck part forgets (a LuGre-type state)",
                     "rad")
    parameters = (EffectParameter("memory_tau", "s", 0.0, "time constant of the velocity lag "
                                  "of the Stribeck part (0: no memory)"),
                  EffectParameter("memory_slip", "rad", 0.0, "slip angle over which a "
                                  "LuGre-type Stribeck state relaxes, T_sl / sigma_0 "
                                  "(0: none)"))
    law_fields = ("memory_tau", "memory_slip")
    description = "frictional memory: the friction lags behind the velocity"
    acts_in = ("lower", "breakaway")
    extension_units = {"memory_tau": "s", "memory_slip": "rad"}
    shared = ("memory_tau", "memory_slip")
    forms = (LAG, SLIP)
    nonlinear = NonlinearParameter("log_tau_m", (0.03, 0.1, 0.3), (0.003, 3.0))
    slip_nonlinear = NonlinearParameter("log_slip_m", (0.03, 0.1, 0.3), (0.003, 3.0))

    def nonlinear_of(self, form: str = LAG) -> NonlinearParameter:
        return self.slip_nonlinear if form == SLIP else self.nonlinear

    def form_description(self, form: str = LAG) -> str:
        return ("a LuGre-type state that fades over the angle slid and breaks away from the "
                "static level" if form == SLIP else "a lag in time")

    def strength_of(self, form: str = LAG) -> tuple[str, str]:
        return self.slip_strength if form == SLIP else self.strength

    def rig_form(self, strength: float, phase: float, T_sl: float, form: str = LAG
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"memory_slip" if form == SLIP else "memory_tau": strength}, {}

    def stribeck_velocity(self, obs: Any, nl: Mapping[str, float], v: FloatArray,
                          form: str = LAG) -> FloatArray:
        return obs.lag(v, math.exp(nl["log_tau_m"])) if form == LAG else v

    def stribeck_factor(self, obs: Any, nl: Mapping[str, float], S: FloatArray, ref: Any,
                        form: str = LAG) -> FloatArray:
        """In the slip form ``1 + m_s``, ``m_s`` relaxing to ``S - 1`` at the rate ``(T_sl /
        memory_slip) |omega_l| / G``, from 0 at each run's start and break-away. ``G / T_sl =
        rho + (1 - rho) S`` on this fit's shape ``S`` with the nominal fit's ``rho = T_cl /
        T_sl`` (a fixed ratio keeps the columns linear)."""
        if form != SLIP:
            return S
        rho = ref.T_cl / ref.T_sl if ref is not None and ref.T_sl > 0 else 0.0
        level = rho + (1.0 - rho) * S
        rate = np.abs(obs.omega_l) / (math.exp(nl["log_slip_m"])
                                      * np.maximum(level, MIN_LEVEL))
        return 1.0 + obs.relax(S - 1.0, rate, obs.restarts)

    def signature(self, fitter: Any, fit: Any) -> tuple[bool, str]:
        form = fit.model.form_of(self.name) or LAG
        par = self.nonlinear_of(form)
        value = fit.value(par.name)
        lo_b, hi_b = par.bounds
        ok = 1.5 * lo_b < value < hi_b / 1.5
        what = f"lag {value:.3g} s" if form == LAG else f"slip angle {value:.3g} rad"
        return ok, f"{what} (inside its search range: {'yes' if ok else 'no'})"

    def extension(self, fit: Any) -> dict[str, float]:
        form = fit.model.form_of(self.name) or LAG
        key = "memory_slip" if form == SLIP else "memory_tau"
        par = self.nonlinear_of(form).name
        return {key: fit.value(par), f"{key}_se": fit.standard_error(par)}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        key = "memory_slip" if "memory_slip" in extension else "memory_tau"
        return {key: extension[key]}
