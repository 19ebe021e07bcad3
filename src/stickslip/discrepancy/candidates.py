"""The candidate causes: what each adds to the equations (:func:`design`), what keeps a
fitted model valid (:func:`constraints`), and its fitted extension
(:func:`extension_parameters`)."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .observations import BLOCKS, Observations

if TYPE_CHECKING:
    from .fitting import Fit

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


#: The candidate causes, in the order they are reported.
CANDIDATES: tuple[str, ...] = ("position_friction", "frictional_memory", "dwell_stiction",
                               "thermal_drift", "string_damping")
NONE, UNEXPLAINED = "none", "unexplained"
#: The blocks of equations (module docstring), and those in which each extension acts: its
#: held-out gain is measured there (a few hundred break-aways would drown among thousands of
#: windows otherwise).
ACTS_IN: dict[str, tuple[str, ...]] = {
    "position_friction": ("lower", "breakaway"),
    "frictional_memory": ("lower", "breakaway"),
    "dwell_stiction": ("breakaway",),
    "thermal_drift": ("lower", "breakaway"),
    "string_damping": ("upper", "lower"),
    "generic": BLOCKS,
}

#: What each candidate's extension parameters mean, and their units.
EXTENSION_UNITS: dict[str, dict[str, str]] = {
    "position_friction": {"ripple": "-", "ripple_phase": "rad"},
    "frictional_memory": {"memory_tau": "s"},
    "dwell_stiction": {"dwell_gain": "N m", "dwell_tau": "s"},
    "thermal_drift": {"thermal_tau": "s", "d_b_l": "N m s/rad", "d_T_cl": "N m",
                      "d_log_omega_sl": "-", "d_T_static": "N m"},
    "string_damping": {"c_theta": "N m s/rad"},
}

#: Plain-language names for the report.
DESCRIPTIONS: dict[str, str] = {
    "position_friction": "friction that varies with the lower disc's angle (normal-force ripple, "
                         "brake-disc run-out)",
    "frictional_memory": "frictional memory: the friction lags behind the velocity",
    "dwell_stiction": "static friction that grows with the time the disc has stuck",
    "thermal_drift": "friction that drifts as the oil warms with the dissipated power",
    "string_damping": "damping in the string",
    NONE: "nothing: the nominal model is adequate",
    UNEXPLAINED: "a discrepancy that none of the candidate causes explains",
}


NONLINEAR_STARTS = {"log_omega_sl": None, "log_delta_sl": None, "log_tau_m": [0.03, 0.1, 0.3],
             "log_tau_d": [0.3, 1.0, 3.0], "log_tau_th": [300.0, 3000.0]}
NONLINEAR_BOUNDS = {"log_omega_sl": (0.01, 100.0), "log_delta_sl": (0.4, 8.0),
              "log_tau_m": (0.003, 3.0), "log_tau_d": (0.02, 100.0),
              "log_tau_th": (30.0, 1e6)}
NONLINEAR_OF = {"frictional_memory": "log_tau_m", "dwell_stiction": "log_tau_d",
          "thermal_drift": "log_tau_th"}
#: The Stribeck shape: paper name -> the fitted logarithm; the grid the nominal fit also starts
#: from (rad/s, -).
SHAPE = {"omega_sl": "log_omega_sl", "delta_sl": "log_delta_sl"}
SHAPE_GRID = {"log_omega_sl": (0.1, 0.3, 1.0, 3.0), "log_delta_sl": (1.0, 2.0, 4.0)}

#: Largest ``|a|`` and ``|b|`` of the ripple ``1 + a cos + b sin``: an amplitude below 0.99, so
#: that the friction stays positive (``stickslip.model.ExtendedStribeck`` needs ``ripple < 1``).
RIPPLE_BOUND = 0.7


def stribeck_decay(v: FloatArray, omega_sl: float, delta_sl: float) -> FloatArray:
    return np.exp(-(np.abs(v / omega_sl) ** delta_sl))


@dataclass(frozen=True)
class Model:
    """The nominal model plus a set of extensions (candidate names and/or ``"generic"``)."""

    extensions: tuple[str, ...] = ()

    @property
    def nonlinear(self) -> list[str]:
        return ["log_omega_sl", "log_delta_sl"] + [NONLINEAR_OF[e] for e in self.extensions
                                                   if e in NONLINEAR_OF]

    @property
    def name(self) -> str:
        return "+".join(self.extensions) or "nominal"

    def with_(self, ext: str) -> Model:
        return Model(tuple(sorted(set(self.extensions) | {ext},
                                  key=lambda e: (CANDIDATES + ("generic",)).index(e))))


class ReferenceFriction:
    """Friction shape of the nominal fit, for the terms that scale the friction torque
    (ripple, thermal power): fixed, so that those terms stay linear."""

    def __init__(self, obs: Observations, values: Mapping[str, float]):
        v = values
        S = stribeck_decay(obs.omega_l, v["omega_sl"], v["delta_sl"])
        self.level = v["T_cl"] + (v["T_sl"] - v["T_cl"]) * S  # Coulomb-Stribeck level [N m]
        self.power = self.level * np.abs(obs.omega_l) + v["b_l"] * obs.omega_l**2  # [W]
        self.T_sl = v["T_sl"]
        self.dS_dlog_omega = ((v["T_sl"] - v["T_cl"]) * S * v["delta_sl"]
                              * np.abs(obs.omega_l / v["omega_sl"]) ** v["delta_sl"])


def design(obs: Observations, model: Model, nl: Mapping[str, float], ref: ReferenceFriction | None
           ) -> tuple[list[str], dict[str, FloatArray], dict[str, FloatArray]]:
    """Column names and, per block, the design matrix and right-hand side at the nonlinear
    parameters ``nl`` (logarithms), in the paper's parameters (eq. 4 as
    ``T_cl (1 - S) + T_sl S + b_l |omega|``)."""
    om, de = math.exp(nl["log_omega_sl"]), math.exp(nl["log_delta_sl"])
    ext = set(model.extensions)
    cols: dict[str, dict[str, FloatArray]] = {b: dict(obs.blocks()[b].fixed)
                                              for b in ("upper", "lower", "breakaway")}
    lo, bk = obs.lower, obs.breakaway
    v_lag = obs.omega_l
    if "frictional_memory" in ext:
        v_lag = obs.lag(obs.omega_l, math.exp(nl["log_tau_m"]))
    stribeck = lo.direction * lo.integral(stribeck_decay(v_lag, om, de))
    cols["lower"]["T_sl"] = stribeck
    cols["lower"]["T_cl"] = lo.fixed["T_cl"] - stribeck
    # At break-away the static level is T_cl + (T_sl - T_cl) S(v_lag): T_static carries T_sl
    # itself, so these columns are (S - 1) (0 without memory: the lag has decayed during the
    # stick).
    at_break = stribeck_decay(v_lag[obs.breakaway_sample], om, de) - 1.0
    cols["breakaway"]["T_sl"] = at_break
    cols["breakaway"]["T_cl"] = -at_break
    if ref is not None and "position_friction" in ext:
        th = obs.theta_l
        for name, f in (("ripple_cos", np.cos), ("ripple_sin", np.sin)):
            cols["lower"][name] = lo.direction * lo.integral(ref.level * f(th))
            cols["breakaway"][name] = ref.T_sl * f(th[obs.breakaway_sample])
    if "dwell_stiction" in ext:
        cols["breakaway"]["dwell_gain"] = 1.0 - np.exp(-obs.stick_time
                                                       / math.exp(nl["log_tau_d"]))
    if ref is not None and "thermal_drift" in ext:
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        cols["lower"]["d_b_l"] = lo.integral(heat * obs.omega_l)
        cols["lower"]["d_T_cl"] = lo.direction * lo.integral(heat)
        cols["lower"]["d_log_omega_sl"] = lo.direction * lo.integral(heat * ref.dS_dlog_omega)
        cols["breakaway"]["d_T_static"] = heat[obs.breakaway_sample]
    if "string_damping" in ext:
        # J_u w_u' = ... + c alpha_dot;  J_A w_l' = ... - c alpha_dot
        cols["upper"]["c_theta"] = -obs.upper.fixed["_alpha_dot"]
        cols["lower"]["c_theta"] = obs.lower.fixed["_alpha_dot"]
    if "generic" in ext:
        for b, blk in (("upper", obs.upper), ("lower", obs.lower)):
            own = obs.omega_u if b == "upper" else obs.omega_l
            cols[b][f"g_{b}_u_dot"] = blk.fixed["_u_dot"]
            if b == "lower":  # (in the upper equation k_m u is the right-hand side)
                cols[b][f"g_{b}_u"] = blk.fixed["_u"]
            cols[b][f"g_{b}_omega2"] = blk.direction * blk.integral(own**2)
            cols[b][f"g_{b}_alpha3"] = blk.integral(obs.alpha**3)
            cols[b][f"g_{b}_omega_other"] = blk.integral(obs.omega_l if b == "upper"
                                                         else obs.omega_u)
        cols["breakaway"]["g_b_stick"] = np.log(np.maximum(obs.stick_time, 1e-3))
        cols["breakaway"]["g_b_u"] = bk.fixed["_u"]
        cols["breakaway"]["g_b_theta"] = np.cos(obs.theta_l[obs.breakaway_sample])
    names = sorted({n for c in cols.values() for n in c if not n.startswith("_")})
    A, y = {}, {}
    for b, blk in obs.blocks().items():
        A[b] = np.column_stack([cols[b].get(n, np.zeros(blk.size)) for n in names]
                               ) if blk.size else np.zeros((0, len(names)))
        y[b] = blk.y
    return names, A, y


#: A linear inequality ``sum(coefficient * parameter) >= bound`` on the paper's parameters.
Constraint = tuple[dict[str, float], float]


def constraints(obs: Observations, model: Model, nl: Mapping[str, float],
                ref: ReferenceFriction | None) -> list[Constraint]:
    """What makes a fitted model physically valid (what :class:`stickslip.model.Parameters`
    and :class:`stickslip.model.ExtendedStribeck` check), as linear inequalities on the
    coefficients of :func:`design`.

    As :mod:`stickslip.identify` does with the upper disc's forward and backward levels:
    ``T_cu(0+) = T_su + dT_su >= 0`` and ``T_cu(0-) = T_su - dT_su >= 0`` (the static interval
    contains 0), the same for ``b_u +- db_u``; ``T_sl, T_cl, b_l >= 0``; ``c_theta >= 0``,
    ``dwell_gain >= 0``; ripple ``|a|, |b| <= RIPPLE_BOUND``; with thermal drift, ``b_l`` and
    ``T_cl`` non-negative over the range of heat the data saw. Inertias and stiffness are not
    bounded: a fit that wants them <= 0 has no valid model near it, which the stage reports.
    """
    ext = set(model.extensions)
    out: list[Constraint] = [
        ({"T_su": 1.0, "dT_su": 1.0}, 0.0), ({"T_su": 1.0, "dT_su": -1.0}, 0.0),
        ({"b_u": 1.0, "db_u": 1.0}, 0.0), ({"b_u": 1.0, "db_u": -1.0}, 0.0),
        ({"T_sl": 1.0}, 0.0), ({"T_cl": 1.0}, 0.0), ({"b_l": 1.0}, 0.0)]
    if "string_damping" in ext:
        out.append(({"c_theta": 1.0}, 0.0))
    if "dwell_stiction" in ext:
        out.append(({"dwell_gain": 1.0}, 0.0))
    if "position_friction" in ext:
        out += [({n: sign}, -RIPPLE_BOUND) for n in ("ripple_cos", "ripple_sin")
                for sign in (1.0, -1.0)]
    if ref is not None and "thermal_drift" in ext:
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        for h in (float(np.min(heat)), float(np.max(heat))) if heat.size else ():
            out += [({"b_l": 1.0, "d_b_l": h}, 0.0), ({"T_cl": 1.0, "d_T_cl": h}, 0.0)]
    return out


def extension_parameters(fit: Fit) -> dict[str, dict[str, float]]:
    """Per extension of ``fit``: its physical parameters with standard errors."""
    out: dict[str, dict[str, float]] = {}
    for ext in fit.model.extensions:
        if ext == "generic":
            continue
        p: dict[str, float] = {}
        if ext == "position_friction":
            a, b = fit.value("ripple_cos"), fit.value("ripple_sin")
            sa, sb = fit.standard_error("ripple_cos"), fit.standard_error("ripple_sin")
            amp = math.hypot(a, b)
            p = {"ripple": amp, "ripple_se": math.hypot(sa, sb) / math.sqrt(2),
                 "ripple_phase": math.atan2(-b, a)}
        elif ext == "frictional_memory":
            p = {"memory_tau": fit.value("log_tau_m"),
                 "memory_tau_se": fit.standard_error("log_tau_m")}
        elif ext == "dwell_stiction":
            p = {"dwell_gain": fit.value("dwell_gain"),
                 "dwell_gain_se": fit.standard_error("dwell_gain"),
                 "dwell_tau": fit.value("log_tau_d"),
                 "dwell_tau_se": fit.standard_error("log_tau_d")}
        elif ext == "thermal_drift":
            p = {"thermal_tau": fit.value("log_tau_th"),
                 "thermal_tau_se": fit.standard_error("log_tau_th")}
            for n in ("d_b_l", "d_T_cl", "d_log_omega_sl", "d_T_static"):
                p[n], p[n + "_se"] = fit.value(n), fit.standard_error(n)
        elif ext == "string_damping":
            p = {"c_theta": fit.value("c_theta"), "c_theta_se": fit.standard_error("c_theta")}
        out[ext] = {k: float(v) for k, v in p.items()}
    return out
