"""[effects]: every registered effect is declared consistently: its parameters are fields of the
models with units and the models' defaults, its rig form is the plain law at zero strength and
not at a positive one, and the candidates the diagnosis reports are the registry's, in order."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stickslip import discrepancy as D
from stickslip import rig
from stickslip.effects import REGISTRY, candidates
from stickslip.model import NOMINAL, ExtendedStribeck, Parameters, kernel_slots
from stickslip.simulate import friction as kernel_friction

LAW_FIELDS = {f.name: f for f in dataclasses.fields(ExtendedStribeck)}
PARAMETER_FIELDS = {f.name: f for f in dataclasses.fields(Parameters)}
EFFECTS = sorted(REGISTRY)


@pytest.mark.parametrize("name", EFFECTS)
def test_parameters_are_model_fields_with_units_and_defaults(name):
    effect = REGISTRY[name]
    assert effect.name == name
    meaning, unit = effect.strength
    assert meaning and unit, name
    declared = {p.name for p in effect.parameters}
    assert declared == set(effect.law_fields) | set(effect.parameter_fields), name
    for p in effect.parameters:
        assert p.unit and p.description, (name, p)
        field = LAW_FIELDS.get(p.name) if p.name in effect.law_fields else \
            PARAMETER_FIELDS.get(p.name)
        assert field is not None, f"{name}: {p.name} is not a field of its model"
        assert field.default == p.default, (name, p.name, field.default, p.default)
    assert not set(effect.law_fields) & {"T_sl", "T_cl", "omega_sl", "delta_sl", "b_l"}


@pytest.mark.parametrize("name", EFFECTS)
def test_the_kernel_reads_every_friction_field_of_an_effect(name):
    """The compiled law takes an effect's fields by name: each has its slot constant in
    ``stickslip.simulate.friction`` (``ES_<FIELD>``), at the field's position in the packing."""
    slots = kernel_slots(ExtendedStribeck)
    for field in REGISTRY[name].law_fields:
        constant = f"ES_{field.upper()}"
        assert getattr(kernel_friction, constant, None) == slots[field], (name, constant)


def _torques(params: Parameters, law: ExtendedStribeck) -> np.ndarray:
    """Slip torques and static limits of ``law`` over velocities, angles and friction states,
    with the parameter set's string damping."""
    omega = np.linspace(-3.0, 3.0, 61)
    out = [np.array([params.c_theta])]
    for theta in (0.0, 1.0, 4.0):
        for z in ((0.0, 0.0, 0.0, 0.0), (0.5, 0.1, 2.0, -0.4)):
            for d in (-1, 1):
                out.append(np.atleast_1d(law.slip_torque(omega, d, theta, z)))
            out.append(np.array(law.static_limits(theta, z)))
    return np.concatenate(out)


@pytest.mark.parametrize("name", EFFECTS)
def test_rig_form_is_the_plain_law_at_zero_strength_only(name):
    effect = REGISTRY[name]
    plain = _torques(NOMINAL, ExtendedStribeck.from_law(NOMINAL.lower_friction))
    off = _torques(*rig.Effect(name, 0.0).apply(NOMINAL))
    assert np.array_equal(off, plain), name
    law, fields = effect.rig_form(0.1, 0.3, NOMINAL.T_sl)
    assert set(law) <= set(effect.law_fields) and set(fields) <= set(effect.parameter_fields)
    if effect.motor:
        assert not law and not fields and effect.motor_lag(0.1) == 0.1
        return
    assert effect.motor_lag(0.1) == 0.0
    # (a dwell acts through the friction state's dynamics, not the torque at a given state)
    for form in effect.forms:
        on = rig.Effect(name, 0.1, phase=0.3, form=form).apply(NOMINAL)
        assert on != (NOMINAL, ExtendedStribeck.from_law(NOMINAL.lower_friction)), name
        changed = {f for f in LAW_FIELDS if getattr(on[1], f) != getattr(
            ExtendedStribeck.from_law(NOMINAL.lower_friction), f)}
        changed |= {f for f in PARAMETER_FIELDS if getattr(on[0], f) != getattr(NOMINAL, f)}
        assert changed <= set(effect.law_fields) | set(effect.parameter_fields), (name, changed)
    with pytest.raises(ValueError, match="has no form"):
        rig.Effect(name, 0.1, form="no such form")


def test_rig_effects_come_from_the_registry():
    assert list(rig.EFFECTS) == ["none", *REGISTRY]
    for name, effect in REGISTRY.items():
        assert rig.EFFECTS[name] == effect.strength


def test_candidates_are_the_registry_in_order():
    names = tuple(e.name for e in candidates())
    assert names == D.CANDIDATES
    assert [n for n in REGISTRY if REGISTRY[n].candidate] == list(D.CANDIDATES)
    assert set(D.ACTS_IN) == {*D.CANDIDATES, D.candidates.CURVE, "generic"}
    assert set(D.EXTENSION_UNITS) == set(D.CANDIDATES) <= set(D.DESCRIPTIONS)
    nonlinear = [p.name for e in candidates() for f in e.forms if (p := e.nonlinear_of(f))]
    assert len(set(nonlinear)) == len(nonlinear)
    assert set(nonlinear) <= set(D.candidates.NONLINEAR_BOUNDS)
    assert set(D.candidates.CONSTRAINT_ORDER) <= set(D.CANDIDATES)


class _Fit:
    """A stand-in fit: every coefficient 0.5, every standard error 0.1."""

    names: tuple[str, ...] = ()
    model = D.Model()

    def value(self, name: str) -> float:
        return 0.5

    def standard_error(self, name: str) -> float:
        return 0.1


@pytest.mark.parametrize("effect", candidates(), ids=lambda e: e.name)
def test_candidate_declaration_is_complete(effect):
    assert effect.description and effect.acts_in
    assert set(effect.acts_in) <= set(D.BLOCKS)
    units = effect.extension_units
    assert units and all(units.values()), effect.name
    ext = effect.extension(_Fit())
    # Each key declared, in the declared order (an effect with several forms reports the keys
    # of the form fitted: here the first).
    keys = [k for k in ext if not k.endswith("_se")]
    assert keys == [k for k in units if k in keys], effect.name
    assert all(k.removesuffix("_se") in units for k in ext)
    assert set(effect.law_fields_of(ext)) <= set(effect.law_fields)
    assert set(effect.parameter_fields_of({"c_theta": 0.5})) <= set(effect.parameter_fields)
    if effect.drift_fields:
        assert set(effect.drift_fields) | {effect.drift_tau} <= set(units)
    for par in filter(None, map(effect.nonlinear_of, effect.forms)):
        lo, hi = par.bounds
        assert 0 < lo < min(par.starts) <= max(par.starts) < hi
        assert math.isfinite(par.default())


def test_constraints_follow_the_declared_order():
    """The candidates' constraints follow the nominal ones in ``CONSTRAINT_ORDER`` (the rows'
    order changes the path of the constrained solve)."""
    model = D.Model(D.CANDIDATES)
    rows = D.constraints(None, model, {}, None)  # (thermal drift's need the reference shape)
    expected = [row for name in D.candidates.CONSTRAINT_ORDER
                for row in REGISTRY[name].constraints(None, {}, None)]
    assert len(expected) > 2 and rows[-len(expected):] == expected
