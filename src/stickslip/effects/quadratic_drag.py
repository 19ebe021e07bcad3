"""Quadratic drag: the oil's hydrodynamic drag, ``b_q omega |omega|`` on the lower disc. Not a
missing physical cause but a friction curve whose shape eq. (4) cannot take: the diagnosis must
refine the curve (its ``curve`` step), not name a cause nor call it unexplained."""

from __future__ import annotations

from .base import Effect, EffectParameter


class QuadraticDrag(Effect):
    """The virtual set-up adds ``strength omega |omega|`` to the lower disc's friction."""

    name = "quadratic_drag"
    strength = ("coefficient of the drag torque b_q omega |omega|", "N m s^2/rad^2")
    parameters = (EffectParameter("b_q", "N m s^2/rad^2", 0.0, "quadratic drag coefficient"),)
    law_fields = ("b_q",)
    candidate = False

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"b_q": strength}, {}
