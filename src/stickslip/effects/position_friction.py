"""Position-dependent friction (normal-force ripple, brake-disc run-out): the lower disc's
Coulomb-Stribeck torque times ``1 + ripple cos(theta_l + ripple_phase)``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import Constraint, Effect, EffectParameter, FloatArray

#: Largest ``|a|`` and ``|b|`` of the fitted ripple ``1 + a cos + b sin``: an amplitude below
#: 0.99, so that the friction stays positive (``ExtendedStribeck`` needs ``ripple < 1``).
RIPPLE_BOUND = 0.7


class PositionFriction(Effect):
    """The virtual set-up multiplies the lower-disc friction by ``1 + strength cos(theta_l +
    phase)``; the candidate fits ``1 + a cos theta_l + b sin theta_l`` on the nominal fit's
    Coulomb-Stribeck level (in slip, and at break-away on ``T_sl``)."""

    name = "position_friction"
    strength = ("relative amplitude of the friction ripple over one revolution", "-")
    parameters = (
        EffectParameter("ripple", "-", 0.0, "relative amplitude of the friction ripple"),
        EffectParameter("ripple_phase", "rad", 0.0, "phase of the ripple in the lower-disc "
                        "angle"),
    )
    law_fields = ("ripple", "ripple_phase")
    description = ("friction that varies with the lower disc's angle (normal-force ripple, "
                   "brake-disc run-out)")
    acts_in = ("lower", "breakaway")
    extension_units = {"ripple": "-", "ripple_phase": "rad"}

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"ripple": strength, "ripple_phase": phase}, {}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any) -> None:
        if ref is None:
            return
        lo, th = obs.lower, obs.theta_l
        for name, f in (("ripple_cos", np.cos), ("ripple_sin", np.sin)):
            cols["lower"][name] = lo.direction * lo.integral(ref.level * f(th))
            cols["breakaway"][name] = ref.T_sl * f(th[obs.breakaway_sample])

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any) -> list[Constraint]:
        return [({n: sign}, -RIPPLE_BOUND) for n in ("ripple_cos", "ripple_sin")
                for sign in (1.0, -1.0)]

    def extension(self, fit: Any) -> dict[str, float]:
        a, b = fit.value("ripple_cos"), fit.value("ripple_sin")
        sa, sb = fit.standard_error("ripple_cos"), fit.standard_error("ripple_sin")
        return {"ripple": math.hypot(a, b), "ripple_se": math.hypot(sa, sb) / math.sqrt(2),
                "ripple_phase": math.atan2(-b, a)}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        return {"ripple": extension["ripple"], "ripple_phase": extension["ripple_phase"]}
