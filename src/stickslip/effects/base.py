"""What a physical effect the paper's model lacks declares (:class:`Effect`): one place per
effect for its parameters, the virtual set-up's form of it, and the discrepancy stage's
candidate for it. The registry is :data:`stickslip.effects.REGISTRY`.

An effect declares, in the spirit of the docstring of scipy's ``OdeSolver``:

``name``                the effect's name (``rig.Effect.name``, a candidate of the diagnosis)
``strength``            what the virtual set-up's one ``strength`` means and its unit
``parameters``          the model parameters it sets (:class:`EffectParameter`: name, unit,
                        default, description), each a field of
                        :class:`stickslip.model.ExtendedStribeck` (``law_fields``: the kernel
                        reads them by these names) or of :class:`stickslip.model.Parameters`
                        (``parameter_fields``)
:meth:`rig_form`        how a strength becomes those fields (the true model of the rig)
``motor``               whether it acts on the motor, not on friction (:meth:`motor_lag`)
``candidate``           whether the diagnosis tests it; then also:
``description``         plain language for the report
``acts_in``             the blocks of equations its held-out gain is measured in
``extension_units``     its fitted extension's parameters and their units
``nonlinear``           its nonlinear parameter (:class:`NonlinearParameter`: fitted as a
                        logarithm, start values, bounds), or None; ``fits_at_breakaway``
                        whether the break-away equations enter its fit
``own_units``           its coefficients that act in both equations (fitted in own units)
``orders``              the orders of its form the diagnosis tries (harmonics of the angle),
                        the one of the smallest held-out error kept; an effect with more than
                        one takes ``order=`` in :meth:`add_columns` and :meth:`constraints`
``forms``               the forms of its law the diagnosis tries (names, e.g. a friction
                        memory's time ``lag`` and LuGre-type ``slip``), the one of the larger
                        held-out gain kept; an effect with more than one takes ``form=`` in
                        :meth:`stribeck_velocity` and :meth:`stribeck_factor`, reads it from
                        a fit's model (``fit.model.form_of(name)``), and its nonlinear
                        parameter is :meth:`nonlinear_of` the form
``per_run_forms``       whether its coefficients are fitted once for every run and/or once per
                        run (:meth:`per_run_forms`: a quantity the logs do not fix from run to
                        run, such as the angle's zero); the form of the smaller held-out error
                        is kept
``drift_fields``        for a drift with the oil's heat, the changes per unit heat the
                        simulated law takes (``drift_tau`` the heat's time constant)
``shared``              its extension's parameters that should be the same in every
                        condition of the rig, tested across conditions
:meth:`stribeck_velocity`  the velocity the Stribeck part sees (default: ``omega_l``)
:meth:`stribeck_factor` the Stribeck factor the slip equations see (default: that of the
                        velocity), a state of the friction in a law with one
:meth:`add_columns`     its design columns per block of equations
:meth:`constraints`     what keeps a fitted extension physically valid (linear inequalities)
:meth:`signature`       the physics it must show besides a held-out gain
:meth:`extension`       its fitted extension (parameters with standard errors)
:meth:`law_fields_of`   how that extension becomes :class:`~stickslip.model.ExtendedStribeck`
                        fields (:meth:`law_fields_of_runs`: those a run has of its own);
                        :meth:`parameter_fields_of`, :class:`~stickslip.model.Parameters`
                        fields

Nothing here imports the discrepancy stage: the methods receive its objects (observations,
reference friction, fitter, fit) and use only their documented attributes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
#: A linear inequality ``sum(coefficient * parameter) >= bound`` on the fitted coefficients.
Constraint = tuple[dict[str, float], float]


#: A coefficient fitted once per run is named ``<name>@<run index>`` (:func:`per_run_name`).
PER_RUN_SEPARATOR = "@"


def per_run_name(name: str, run: int) -> str:
    """The name of coefficient ``name`` of run ``run`` (its index in the condition)."""
    return f"{name}{PER_RUN_SEPARATOR}{run:04d}"


def run_of_name(name: str) -> int | None:
    """The run index of a coefficient fitted per run (:func:`per_run_name`), else None."""
    _, sep, tail = name.rpartition(PER_RUN_SEPARATOR)
    return int(tail) if sep else None


@dataclass(frozen=True, slots=True)
class EffectParameter:
    """A model parameter an effect sets: its name (a field of ``ExtendedStribeck`` or
    ``Parameters``), unit, default (the value at which the effect is off, or a time constant's
    neutral value) and meaning."""

    name: str
    unit: str
    default: float
    description: str


@dataclass(frozen=True, slots=True)
class NonlinearParameter:
    """A nonlinear parameter of a candidate's design, fitted as its logarithm ``name``:
    ``starts`` [its unit] the values a fit starts from (the best of them), ``bounds`` its
    range."""

    name: str
    starts: tuple[float, ...]
    bounds: tuple[float, float]

    def default(self) -> float:
        """The logarithm of the middle start value."""
        return math.log(self.starts[len(self.starts) // 2])


class Effect:
    """A physical effect the paper's model lacks (module docstring). Subclasses set the class
    attributes and override the methods that apply to them; the defaults are "does nothing"."""

    name: ClassVar[str]
    strength: ClassVar[tuple[str, str]]
    parameters: ClassVar[tuple[EffectParameter, ...]] = ()
    law_fields: ClassVar[tuple[str, ...]] = ()
    parameter_fields: ClassVar[tuple[str, ...]] = ()
    motor: ClassVar[bool] = False
    candidate: ClassVar[bool] = True
    description: ClassVar[str] = ""
    acts_in: ClassVar[tuple[str, ...]] = ()
    extension_units: ClassVar[dict[str, str]] = {}
    nonlinear: ClassVar[NonlinearParameter | None] = None
    #: Whether the break-away equations enter the fit of its nonlinear parameter (they do only
    #: for a parameter that lives there alone).
    fits_at_breakaway: ClassVar[bool] = False
    #: Its coefficients that act in the upper equation too (fitted in their own units).
    own_units: ClassVar[tuple[str, ...]] = ()
    #: The orders of its form the diagnosis tries (module docstring).
    orders: ClassVar[tuple[int, ...]] = (1,)
    #: The forms of its law the diagnosis tries (module docstring); ``("",)``: one.
    forms: ClassVar[tuple[str, ...]] = ("",)
    #: For a drift with the oil's heat: the extension's changes per unit heat that the
    #: simulated law takes at each heat level, and the extension's heat time constant.
    drift_fields: ClassVar[tuple[str, ...]] = ()
    drift_tau: ClassVar[str] = ""
    #: Its extension's parameters that should be the same in every condition of one rig (a
    #: property of the string, a time constant of the contact or the oil), tested for it
    #: across the conditions where it is named (:mod:`stickslip.discrepancy.pooling`).
    shared: ClassVar[tuple[str, ...]] = ()

    # -- the virtual set-up -------------------------------------------------------------------
    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        """The true model at ``strength`` (``phase`` [rad] where it has one; ``T_sl`` [N m]
        the plain law's static level): ``(ExtendedStribeck fields, Parameters fields)``."""
        return {}, {}

    def per_run_forms(self, obs: Any) -> tuple[bool, ...]:
        """The forms the diagnosis tries for these observations: its coefficients once for
        every run (False) and/or once per run (True; each named :func:`per_run_name`, fitted
        in the runs of its own and cross-fitted within a held-out run). Default: once."""
        return (False,)

    def strength_of(self, form: str = "") -> tuple[str, str]:
        """What the virtual set-up's ``strength`` means in ``form``, and its unit (default:
        :attr:`strength`)."""
        return self.strength

    def form_description(self, form: str = "") -> str:
        """Plain words for ``form`` of its law, for the report ("" where it has one form)."""
        return ""

    def nonlinear_of(self, form: str = "") -> NonlinearParameter | None:
        """Its nonlinear parameter in ``form`` (default: :attr:`nonlinear`)."""
        return self.nonlinear

    def motor_lag(self, strength: float) -> float:
        """Time constant [s] of a first-order lag of the motor torque (0: none)."""
        return 0.0

    # -- the diagnosis (stickslip.discrepancy) ---------------------------------------------------
    def stribeck_velocity(self, obs: Any, nl: Mapping[str, float], v: FloatArray) -> FloatArray:
        """The velocity the Stribeck part sees, given ``v`` (default: unchanged)."""
        return v

    def stribeck_factor(self, obs: Any, nl: Mapping[str, float], S: FloatArray, ref: Any
                        ) -> FloatArray:
        """The Stribeck factor the slip equations see per sample, given ``S`` (that of the
        velocity the Stribeck part sees; default: unchanged)."""
        return S

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any) -> None:
        """Add the effect's design columns to ``cols`` (block -> name -> column) at the
        nonlinear parameters ``nl`` (logarithms); ``ref``: the nominal fit's friction shape,
        or None before there is one."""

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any) -> list[Constraint]:
        """What keeps the fitted extension physically valid."""
        return []

    def signature(self, fitter: Any, fit: Any) -> tuple[bool, str]:
        """Whether the physics shows (besides a held-out gain), and a note saying why."""
        return True, ""

    def extension(self, fit: Any) -> dict[str, float]:
        """The fitted extension's parameters (:attr:`extension_units`) with standard errors
        (``<name>_se``)."""
        return {}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        """The :class:`~stickslip.model.ExtendedStribeck` fields of a fitted extension."""
        return {}

    def law_fields_of_runs(self, fit: Any) -> dict[int, dict[str, float]]:
        """Per run (its index in the condition) the law's fields that the run has of its own
        (in a per-run form: a ripple's phase), over :meth:`law_fields_of`'s; default none."""
        return {}

    def parameter_fields_of(self, values: Mapping[str, float]) -> dict[str, float]:
        """The :class:`~stickslip.model.Parameters` fields of a fitted model's ``values``."""
        return {}

