"""Dwell-time stiction: the static level grows with the time the lower disc has stuck,
``dz_d/dt = (dwell_gain - z_d) / dwell_tau`` while sticking, ``-z_d / dwell_reset_tau`` while
slipping; the static level is ``T_sl + z_d``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import Constraint, Effect, EffectParameter, FloatArray, NonlinearParameter


class DwellStiction(Effect):
    """The virtual set-up lets the static friction grow towards ``T_sl (1 + strength)`` with
    time constant 2 s and decay within 0.02 s of slipping; the candidate fits the break-away
    level ``G (1 - exp(-t_s / tau_d))`` against the preceding stick time ``t_s``."""

    name = "dwell_stiction"
    strength = ("relative growth of the static friction while sticking", "-")
    parameters = (
        EffectParameter("dwell_gain", "N m", 0.0, "growth of the static level over a long "
                        "stick"),
        EffectParameter("dwell_tau", "s", 1.0, "time constant of the growth while sticking"),
        EffectParameter("dwell_reset_tau", "s", 0.02, "time constant of its decay in slip"),
    )
    law_fields = ("dwell_gain", "dwell_tau", "dwell_reset_tau")
    description = "static friction that grows with the time the disc has stuck"
    acts_in = ("breakaway",)
    extension_units = {"dwell_gain": "N m", "dwell_tau": "s"}
    shared = ("dwell_tau",)
    nonlinear = NonlinearParameter("log_tau_d", (0.3, 1.0, 3.0), (0.02, 100.0))
    #: Its time constant lives at break-away alone: those equations enter its nonlinear fit.
    fits_at_breakaway = True

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"dwell_gain": strength * T_sl, "dwell_tau": 2.0, "dwell_reset_tau": 0.02}, {}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any) -> None:
        cols["breakaway"]["dwell_gain"] = 1.0 - np.exp(-obs.stick_time
                                                       / math.exp(nl["log_tau_d"]))

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any) -> list[Constraint]:
        return [({"dwell_gain": 1.0}, 0.0)]

    def signature(self, fitter: Any, fit: Any) -> tuple[bool, str]:
        """A growth that is positive, over a time constant inside its search range: one at
        its short end grows at once, which sets the few shortest sticks apart from the rest
        (a slow passage through an encoder count read as a stick, its "break-away" below the
        static level), not a growth with the time stuck."""
        g, s = fit.value("dwell_gain"), fit.standard_error("dwell_gain")
        tau = fit.value("log_tau_d")
        lo_b, hi_b = self.nonlinear.bounds
        grows, inside = g > 2 * s, 1.5 * lo_b < tau < hi_b / 1.5
        return grows and inside, (
            f"static friction grows with stick time by {g:.3g} +- {s:.2g} N m (> 0: "
            f"{'yes' if grows else 'no'}) over {tau:.3g} s (inside its search range: "
            f"{'yes' if inside else 'no'})")

    def extension(self, fit: Any) -> dict[str, float]:
        return {"dwell_gain": fit.value("dwell_gain"),
                "dwell_gain_se": fit.standard_error("dwell_gain"),
                "dwell_tau": fit.value("log_tau_d"),
                "dwell_tau_se": fit.standard_error("log_tau_d")}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        return {"dwell_gain": extension["dwell_gain"], "dwell_tau": extension["dwell_tau"]}
