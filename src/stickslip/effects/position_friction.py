"""Position-dependent friction (normal-force ripple, brake-disc run-out): the lower disc's
Coulomb-Stribeck torque times ``1 + ripple cos(ripple_order theta_l + ripple_phase)``; the
candidate fits as many harmonics of the angle as the held-out gain supports."""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import Constraint, Effect, EffectParameter, FloatArray

#: Largest ``|a|`` and ``|b|`` of the fitted ripple ``1 + a cos + b sin``: an amplitude below
#: 0.99, so that the friction stays positive (``ExtendedStribeck`` needs ``ripple < 1``); with
#: ``H`` harmonics each coefficient is bounded by this over ``H``.
RIPPLE_BOUND = 0.7


def _names(h: int) -> tuple[str, str]:
    """The coefficients of harmonic ``h`` (the first keeps its plain names)."""
    suffix = "" if h == 1 else f"_{h}"
    return f"ripple_cos{suffix}", f"ripple_sin{suffix}"


class PositionFriction(Effect):
    """The virtual set-up multiplies the lower-disc friction by ``1 + strength
    cos(ripple_order theta_l + phase)``; the candidate fits ``1 + sum_h a_h cos(h theta_l) +
    b_h sin(h theta_l)``, ``h = 1..H`` (``H`` in :attr:`orders`, chosen by the held-out gain),
    on the nominal fit's Coulomb-Stribeck level (in slip, and at break-away on ``T_sl``). The
    simulator takes one harmonic: the extended model's law has the largest."""

    name = "position_friction"
    strength = ("relative amplitude of the friction ripple over one revolution", "-")
    parameters = (
        EffectParameter("ripple", "-", 0.0, "relative amplitude of the friction ripple"),
        EffectParameter("ripple_phase", "rad", 0.0, "phase of the ripple in the lower-disc "
                        "angle"),
        EffectParameter("ripple_order", "1/rev", 1.0, "periods of the ripple per revolution"),
    )
    law_fields = ("ripple", "ripple_phase", "ripple_order")
    description = ("friction that varies with the lower disc's angle (normal-force ripple, "
                   "brake-disc run-out)")
    acts_in = ("lower", "breakaway")
    extension_units = {"ripple": "-", "ripple_phase": "rad", "ripple_order": "1/rev",
                       "harmonics": "-"}
    orders = (1, 2, 3)

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"ripple": strength, "ripple_phase": phase}, {}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any, order: int = 1) -> None:
        if ref is None:
            return
        lo, th = obs.lower, obs.theta_l

        def ripple(h: int, f: Any) -> tuple[FloatArray, FloatArray]:
            return (lo.direction * lo.integral(ref.level * f(h * th)),
                    ref.T_sl * f(h * th[obs.breakaway_sample]))

        for h in range(1, order + 1):
            for name, f in zip(_names(h), (np.cos, np.sin), strict=True):
                # On the fixed reference level, no nonlinear parameter: once for every design.
                cols["lower"][name], cols["breakaway"][name] = ref.once(
                    name, functools.partial(ripple, h, f))

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any, order: int = 1
                    ) -> list[Constraint]:
        return [({n: sign}, -RIPPLE_BOUND / order) for h in range(1, order + 1)
                for n in _names(h) for sign in (1.0, -1.0)]

    def extension(self, fit: Any) -> dict[str, float]:
        """The largest harmonic: ``ripple`` (standard error), ``ripple_phase`` and
        ``ripple_order``; ``harmonics``: how many were fitted (``fit.names``)."""
        harmonics = max(1, sum(_names(h)[0] in fit.names for h in self.orders))
        best: tuple[float, float, float, int] | None = None
        for h in range(1, harmonics + 1):
            ca, cb = _names(h)
            a, b = fit.value(ca), fit.value(cb)
            amp = math.hypot(a, b)
            if best is None or amp > best[0]:
                se = math.hypot(fit.standard_error(ca), fit.standard_error(cb)) / math.sqrt(2)
                best = (amp, se, math.atan2(-b, a), h)
        assert best is not None
        return {"ripple": best[0], "ripple_se": best[1], "ripple_phase": best[2],
                "ripple_order": float(best[3]), "harmonics": float(harmonics)}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        return {"ripple": extension["ripple"], "ripple_phase": extension["ripple_phase"],
                "ripple_order": extension.get("ripple_order", 1.0)}
