"""String damping: a viscous torque ``c_theta (omega_l - omega_u)`` in the string, on both
discs (``c_theta`` of :class:`stickslip.model.Parameters`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .base import Constraint, Effect, EffectParameter, FloatArray


class StringDamping(Effect):
    """A torque ``c alpha_dot`` in both equations of motion, with opposite signs. Its
    signature: ``c`` fitted in either equation alone is positive and the two agree."""

    name = "string_damping"
    strength = ("viscous damping in the string", "N m s/rad")
    parameters = (EffectParameter("c_theta", "N m s/rad", 0.0, "viscous damping in the "
                                  "string"),)
    parameter_fields = ("c_theta",)
    description = "damping in the string"
    acts_in = ("upper", "lower")
    extension_units = {"c_theta": "N m s/rad"}
    shared = ("c_theta",)
    #: Coefficients that act in the upper equation too: fitted in their own units
    #: (``stickslip.discrepancy.Fitter``).
    own_units = ("c_theta",)

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {}, {"c_theta": strength}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any) -> None:
        # J_u w_u' = ... + c alpha_dot;  J_A w_l' = ... - c alpha_dot
        cols["upper"]["c_theta"] = -obs.upper.fixed["_alpha_dot"]
        cols["lower"]["c_theta"] = obs.lower.fixed["_alpha_dot"]

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any) -> list[Constraint]:
        return [({"c_theta": 1.0}, 0.0)]

    def signature(self, fitter: Any, fit: Any) -> tuple[bool, str]:
        c_u = fitter.coefficient_from_block(fit, "c_theta", "upper")
        c_l = fitter.coefficient_from_block(fit, "c_theta", "lower")
        ok = (c_u[0] > 2 * c_u[1] and c_l[0] > 2 * c_l[1]
              and abs(c_u[0] - c_l[0]) < 3 * math.hypot(c_u[1], c_l[1]))
        note = (f"c_theta from the upper equation {c_u[0]:.3g} +- {c_u[1]:.2g}, from the lower "
                f"{c_l[0]:.3g} +- {c_l[1]:.2g} N m s/rad (both > 0 and agreeing: "
                f"{'yes' if ok else 'no'})")
        return ok, note

    def extension(self, fit: Any) -> dict[str, float]:
        return {"c_theta": fit.value("c_theta"), "c_theta_se": fit.standard_error("c_theta")}

    def parameter_fields_of(self, values: Mapping[str, float]) -> dict[str, float]:
        return {"c_theta": values.get("c_theta", 0.0)}
