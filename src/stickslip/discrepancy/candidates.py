"""The candidate causes: what each adds to the equations (:func:`design`), what keeps a
fitted model valid (:func:`constraints`), and its fitted extension
(:func:`extension_parameters`)."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..effects import REGISTRY, Constraint, Effect, candidates
from ..model import stribeck_decay
from .observations import BLOCKS, Observations

if TYPE_CHECKING:
    from .fitting import Fit

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


#: The candidate causes (:func:`stickslip.effects.candidates`), in the order they are reported.
CANDIDATES: tuple[str, ...] = tuple(e.name for e in candidates())
NONE, UNEXPLAINED = "none", "unexplained"
#: The nominal model's own refinement, tested before any cause: a flexible friction curve of
#: the lower disc (:attr:`Observations.curve_columns`). Not a cause: a misfit of eq. (4)'s
#: form.
CURVE = "curve"
#: The blocks of equations in which each extension acts: its held-out gain is measured there
#: (a few hundred break-aways would drown among thousands of windows otherwise).
ACTS_IN: dict[str, tuple[str, ...]] = {**{e.name: e.acts_in for e in candidates()},
                                       CURVE: ("lower",), "generic": BLOCKS}

#: What each candidate's extension parameters mean, and their units.
EXTENSION_UNITS: dict[str, dict[str, str]] = {e.name: dict(e.extension_units)
                                              for e in candidates()}

#: Plain-language names for the report.
DESCRIPTIONS: dict[str, str] = {
    **{e.name: e.description for e in candidates()},
    NONE: "nothing: the nominal model is adequate",
    UNEXPLAINED: "a discrepancy that none of the candidate causes explains",
}

#: The Stribeck shape: paper name -> the fitted logarithm; the grid the nominal fit also starts
#: from (rad/s, -), and its range.
SHAPE = {"omega_sl": "log_omega_sl", "delta_sl": "log_delta_sl"}
SHAPE_GRID = {"log_omega_sl": (0.1, 0.3, 1.0, 3.0), "log_delta_sl": (1.0, 2.0, 4.0)}
SHAPE_BOUNDS = {"log_omega_sl": (0.01, 100.0), "log_delta_sl": (0.4, 8.0)}
#: Every nonlinear parameter (a logarithm): the values a fit starts from (None: the shape,
#: started as :class:`~stickslip.discrepancy.Fitter` says) and its range.
_EFFECT_NONLINEAR = [p for e in candidates() for f in e.forms if (p := e.nonlinear_of(f))]
NONLINEAR_STARTS: dict[str, tuple[float, ...] | None] = {
    **dict.fromkeys(SHAPE_BOUNDS), **{p.name: p.starts for p in _EFFECT_NONLINEAR}}
NONLINEAR_BOUNDS: dict[str, tuple[float, float]] = {
    **SHAPE_BOUNDS, **{p.name: p.bounds for p in _EFFECT_NONLINEAR}}
#: The order in which the candidates' constraints follow the nominal ones (the rows' order
#: changes the path of the constrained solve, so it is kept as first written); a candidate not
#: listed follows in :data:`CANDIDATES` order.
CONSTRAINT_ORDER: tuple[str, ...] = ("string_damping", "dwell_stiction", "position_friction",
                                     "thermal_drift")


def effects_of(model: Model) -> list[Effect]:
    """The registered effects among a model's extensions, in :data:`CANDIDATES` order."""
    return [REGISTRY[e] for e in model.extensions if e in REGISTRY]


@dataclass(frozen=True)
class Model:
    """The nominal model plus a set of extensions (candidate names, :data:`CURVE` and/or
    ``"generic"``), each at an order of its form (``orders``: name -> order, for an effect
    with several :attr:`~stickslip.effects.Effect.orders`; 1 when not given); ``per_run``: the
    extensions fitted in their per-run form
    (:meth:`~stickslip.effects.Effect.per_run_forms`); ``forms``: name -> the form of its law,
    for an effect with several :attr:`~stickslip.effects.Effect.forms` (its first when not
    given)."""

    extensions: tuple[str, ...] = ()
    orders: tuple[tuple[str, int], ...] = ()
    per_run: tuple[str, ...] = ()
    forms: tuple[tuple[str, str], ...] = ()

    @property
    def nonlinear(self) -> list[str]:
        return ["log_omega_sl", "log_delta_sl"] + [
            p.name for e in effects_of(self) if (p := e.nonlinear_of(self.form_of(e.name)))]

    @property
    def name(self) -> str:
        def one(e: str) -> str:
            form = ([str(self.order_of(e))] * (self.order_of(e) != 1)
                    + [self.form_of(e)] * bool(dict(self.forms).get(e))
                    + ["per run"] * (e in self.per_run))
            return f"{e}[{', '.join(form)}]" if form else e
        return "+".join(map(one, self.extensions)) or "nominal"

    def order_of(self, ext: str) -> int:
        return dict(self.orders).get(ext, 1)

    def form_of(self, ext: str) -> str:
        """The form of ``ext``'s law in this model (its effect's first form if not given)."""
        effect = REGISTRY.get(ext)
        return dict(self.forms).get(ext, effect.forms[0] if effect else "")

    def with_(self, ext: str, order: int = 1, per_run: bool = False, form: str = "") -> Model:
        orders = {**dict(self.orders), ext: order} if order != 1 else dict(self.orders)
        rest = self.without(ext)
        forms = {**dict(rest.forms), **({ext: form} if form else {})}
        return Model(tuple(sorted(set(self.extensions) | {ext},
                                  key=lambda e: ((CURVE,) + CANDIDATES + ("generic",)).index(e))),
                     tuple(sorted(orders.items())),
                     tuple(sorted(set(rest.per_run) | ({ext} if per_run else set()))),
                     tuple(sorted(forms.items())))

    def without(self, ext: str) -> Model:
        return Model(tuple(e for e in self.extensions if e != ext),
                     tuple((n, o) for n, o in self.orders if n != ext),
                     tuple(e for e in self.per_run if e != ext),
                     tuple((n, f) for n, f in self.forms if n != ext))


def _order(model: Model, effect: Effect) -> dict[str, Any]:
    """``order=`` for an effect with several orders of its form, ``per_run=True`` for one in
    its per-run form (else nothing to pass)."""
    out: dict[str, Any] = {"order": model.order_of(effect.name)} if len(effect.orders) > 1 \
        else {}
    if effect.name in model.per_run:
        out["per_run"] = True
    return out


def _form(model: Model, effect: Effect) -> dict[str, str]:
    """``form=`` for an effect with several forms of its law (else nothing to pass)."""
    return {"form": model.form_of(effect.name)} if len(effect.forms) > 1 else {}


class ReferenceFriction:
    """Friction shape of the nominal fit, for the terms that scale the friction torque
    (ripple, thermal power): fixed, so that those terms stay linear, and those of them that
    have no nonlinear parameter are computed once (:meth:`once`)."""

    def __init__(self, obs: Observations, values: Mapping[str, float]):
        v = values
        S = stribeck_decay(obs.omega_l, v["omega_sl"], v["delta_sl"])
        self.level = v["T_cl"] + (v["T_sl"] - v["T_cl"]) * S  # Coulomb-Stribeck level [N m]
        self.power = self.level * np.abs(obs.omega_l) + v["b_l"] * obs.omega_l**2  # [W]
        self.T_sl, self.T_cl = v["T_sl"], v["T_cl"]
        self.dS_dlog_omega = ((v["T_sl"] - v["T_cl"]) * S * v["delta_sl"]
                              * np.abs(obs.omega_l / v["omega_sl"]) ** v["delta_sl"])
        self._columns: dict[str, Any] = {}

    def once(self, name: str, compute: Callable[[], Any]) -> Any:
        """The columns ``name`` of a term on this shape that do not depend on the nonlinear
        parameters: ``compute()`` the first time, kept for every later design."""
        if name not in self._columns:
            self._columns[name] = compute()
        return self._columns[name]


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
    effects = effects_of(model)
    v_lag = obs.omega_l
    for effect in effects:
        v_lag = effect.stribeck_velocity(obs, nl, v_lag, **_form(model, effect))
    S = stribeck_decay(v_lag, om, de)
    for effect in effects:
        S = effect.stribeck_factor(obs, nl, S, ref, **_form(model, effect))
    stribeck = lo.direction * lo.integral(S)
    cols["lower"]["T_sl"] = stribeck
    cols["lower"]["T_cl"] = lo.fixed["T_cl"] - stribeck
    # At break-away the static level is T_cl + (T_sl - T_cl) S: T_static carries T_sl itself,
    # so these columns are (S - 1) (0 without memory: the lag has decayed during the stick; a
    # LuGre-type state starts from 1 at every break-away).
    at_break = S[obs.breakaway_sample] - 1.0
    cols["breakaway"]["T_sl"] = at_break
    cols["breakaway"]["T_cl"] = -at_break
    if CURVE in ext:
        cols["lower"].update(obs.curve_columns)
    for effect in effects:
        effect.add_columns(cols, obs, nl, ref, **_order(model, effect))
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




def constraints(obs: Observations, model: Model, nl: Mapping[str, float],
                ref: ReferenceFriction | None) -> list[Constraint]:
    """What makes a fitted model physically valid (what :class:`stickslip.model.Parameters`
    and :class:`stickslip.model.ExtendedStribeck` check), as linear inequalities on the
    coefficients of :func:`design`.

    As :mod:`stickslip.identify` does with the upper disc's forward and backward levels:
    ``T_cu(0+) = T_su + dT_su >= 0`` and ``T_cu(0-) = T_su - dT_su >= 0`` (the static interval
    contains 0), the same for ``b_u +- db_u``; ``T_sl, T_cl, b_l >= 0``; then each extension's
    (:meth:`stickslip.effects.Effect.constraints`): ``c_theta >= 0``, ``dwell_gain >= 0``;
    ripple ``|a|, |b| <= RIPPLE_BOUND``; with thermal drift, ``b_l`` and ``T_cl``
    non-negative over the range of heat the data saw. Inertias and stiffness are not
    bounded: a fit that wants them <= 0 has no valid model near it, which the stage reports.
    """
    out: list[Constraint] = [
        ({"T_su": 1.0, "dT_su": 1.0}, 0.0), ({"T_su": 1.0, "dT_su": -1.0}, 0.0),
        ({"b_u": 1.0, "db_u": 1.0}, 0.0), ({"b_u": 1.0, "db_u": -1.0}, 0.0),
        ({"T_sl": 1.0}, 0.0), ({"T_cl": 1.0}, 0.0), ({"b_l": 1.0}, 0.0)]
    order = CONSTRAINT_ORDER + tuple(c for c in CANDIDATES if c not in CONSTRAINT_ORDER)
    rank = {n: k for k, n in enumerate(order)}
    for effect in sorted(effects_of(model), key=lambda e: rank[e.name]):
        out += effect.constraints(obs, nl, ref, **_order(model, effect))
    return out


def extension_parameters(fit: Fit) -> dict[str, dict[str, float]]:
    """Per extension of ``fit``: its physical parameters with standard errors
    (:meth:`stickslip.effects.Effect.extension`)."""
    return {e.name: {k: float(v) for k, v in e.extension(fit).items()}
            for e in effects_of(fit.model)}
