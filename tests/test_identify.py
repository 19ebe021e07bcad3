"""Identification on virtual-set-up data with known truth."""

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest

from stickslip.identify import (
    FIT_NAMES,
    IdentificationSettings,
    identify,
    make_segments,
    prepare_run,
)
from stickslip.logs import Condition, ConditionInfo
from stickslip.model import NOMINAL, Parameters
from stickslip.rig import ConditionSpec, Effect, Protocol, Sensing, record_condition
from stickslip.simulate import simulate

SMALL = Protocol(staircase_levels=(0.4, 1.0, 2.0, 3.0, 4.0), staircase_dwell_s=10.0,
                 constant_u=(1.5,), constant_duration_s=30.0,
                 steady_u_c=(0.6, 1.2, 2.0, 3.0, 4.3), steady_duration_s=30.0)
#: Tolerances of the issue: 2 %, and 5 % for the Stribeck shape and the Coulomb level. The
#: upper disc's asymmetries are small differences of large terms: judged by absolute error.
REL_TOL = {"omega_sl": 0.05, "delta_sl": 0.05, "T_cl": 0.05}
ABS_TOL = {"dT_su": 0.02 * NOMINAL.T_su, "db_u": 0.02 * NOMINAL.b_u}


def _condition(name, params, seed, protocol=SMALL, sensing=None):
    info = ConditionInfo(id=name, normal_force_N=20.5, temperature_C=(25.0, 30.0),
                         lubricant="ondina oil 68", known={"k_m": params.k_m})
    runs = record_condition(ConditionSpec(info, params, Effect()), sensing or Sensing(),
                            protocol, seed)
    return Condition(info, tuple(r.run for r in runs))


@pytest.fixture(scope="module")
def nominal_condition():
    return _condition("nominal", NOMINAL, seed=5)


def _errors(values, truth):
    out = {}
    for name in FIT_NAMES:
        true = getattr(truth, name)
        out[name] = (abs(values[name] - true) if name in ABS_TOL
                     else abs(values[name] - true) / abs(true))
    return out


def _within_tolerance(values, truth):
    err = _errors(values, truth)
    return {n: e for n, e in err.items() if e > ABS_TOL.get(n, REL_TOL.get(n, 0.02))}


def test_encoder_quantum_is_found_when_no_single_count_step_occurs(nominal_condition):
    q = 2 * np.pi / 2000
    rng = np.random.default_rng(0)
    counts = np.cumsum(rng.integers(2, 6, 500))  # never a one-count increment
    run = next(r for r in nominal_condition.runs if r.run == "ss_02_rest")
    run = dataclasses.replace(run, t=run.t[:500], u=run.u[:500], theta_u=counts * q + 0.3,
                              theta_l=run.theta_l[:500])
    prepared = prepare_run("nominal", run, IdentificationSettings())
    assert prepared.quantum_u == pytest.approx(q, rel=1e-9)


def test_stick_phases_are_found_from_quantised_angles(nominal_condition):
    run = next(r for r in nominal_condition.runs if r.run == "ss_02_rest")
    rest = prepare_run("nominal", run, IdentificationSettings(stick_min_s=0.1)).rest_l
    truth = simulate(NOMINAL, run.u_c, run.t)  # the rig without sensing (noise aside)
    # A disc that starts to slip shows it only once it has moved by a count: the boundaries are
    # resolved to a fraction of a second, everything else must agree.
    switches = truth.switches.t[truth.switches.disc == "lower"].to_numpy()
    far = np.min(np.abs(run.t[:, None] - switches[None, :]), axis=1) > 0.3
    assert np.mean(rest[far] == (truth.mode_l[far] == 0)) > 0.995
    assert rest.any() and (~rest).any()


def test_a_break_away_into_steady_slip_is_one_horizon_long_not_the_rest_of_the_run(
        nominal_condition):
    settings = IdentificationSettings()
    prepared = [prepare_run("nominal", r, settings) for r in nominal_condition.runs]
    segments = make_segments(prepared, {"nominal": 0}, settings)
    by_run = {p.run: p for p in prepared}
    into_slip = 0
    for seg in segments:
        rest = by_run[seg.run].rest_l
        break_away = seg.i0 + int(np.argmin(rest[seg.i0:]))
        if seg.lower_at_rest and not rest[break_away:].any():  # it never sticks again
            into_slip += 1
            assert seg.t_eval[-1] - seg.t_eval[0] <= (settings.pre_break_s + settings.horizon_s
                                                      + 1e-9)
    assert into_slip  # the runs at 4.3 V break away from rest into steady slip


def test_weak_form_beats_differentiation(nominal_condition):
    # The choice of stage 1: the same data, equation error in weak form and with
    # Savitzky-Golay derivatives; the weak form must be the more accurate overall.
    weak = identify([nominal_condition], IdentificationSettings(output_error=False,
                                                                 bootstrap=0))
    diff = identify([nominal_condition], IdentificationSettings(
        output_error=False, bootstrap=0, equation_error="derivatives"))
    e_weak = _errors(weak.values[0], NOMINAL)
    e_diff = _errors(diff.values[0], NOMINAL)
    hard = ("J_u", "J_A", "omega_sl", "delta_sl", "T_cl", "b_l")
    assert sum(e_weak[n] for n in hard) < sum(e_diff[n] for n in hard)
    assert not _within_tolerance(weak.values[0], NOMINAL)


def test_recovery_on_a_small_dataset(nominal_condition):
    result = identify([nominal_condition], IdentificationSettings(bootstrap=200))
    assert _within_tolerance(result.values[0], NOMINAL) == {}
    doc = result.to_dict(0)
    # The standard errors are those of both estimates, the larger reported.
    for name in FIT_NAMES:
        entry = doc["parameters"][name]
        assert entry["standard_error"] == max(entry["standard_error_jacobian"],
                                              entry["standard_error_bootstrap"])
        assert entry["ci95"][0] < entry["value"] < entry["ci95"][1]
    assert doc["parameters"]["k_m"]["status"] == "known"
    assert doc["statistics"]["rms_theta_l_counts"] < 1.0  # down to the encoder's resolution
    # Stage 2 converged by its stated tests: the remaining Gauss-Newton step is a fraction of a
    # standard error (data without a hidden effect: the model is right).
    stats = doc["statistics"]
    assert stats["converged"] and stats["stopping"] in ("converged", "resolution"), stats
    assert stats["gauss_newton_step_standard_errors"] < IdentificationSettings(
        ).resolution_tolerance
    assert not any("stopped before converging" in w for w in doc["warnings"])
    # params.json reads back as a parameter set (what later stages do).
    back = Parameters.from_dict(json.loads(json.dumps(doc)), name="nominal")
    assert back.T_sl == pytest.approx(result.values[0]["T_sl"])


def test_a_fit_stopped_early_says_so_and_threads_change_nothing(nominal_condition):
    settings = IdentificationSettings(bootstrap=0, max_iterations=2)
    one, two = (identify([nominal_condition], settings, threads=n) for n in (1, 2))
    assert one.values == two.values
    doc = one.to_dict(0)
    assert not doc["statistics"]["converged"]
    assert doc["statistics"]["stopping"] == "max_iterations"
    assert any("stopped before converging (max_iterations)" in w for w in doc["warnings"])


def test_stage_2_converges_where_forward_differences_stall():
    # benchmarks/bench_identify.py's protocol and its seed 3: with forward differences only
    # (and damped steps only) the fit stalled at a Gauss-Newton step of 2 standard errors along
    # which the cost rose; central differences make the step a prediction that holds.
    protocol = Protocol(staircase_dwell_s=10.0, constant_u=(0.6, 1.5), constant_duration_s=30.0,
                        steady_u_c=(0.3, 0.9, 1.5, 2.1, 2.7, 3.4, 4.3), steady_duration_s=40.0)
    condition = _condition("table1_3", NOMINAL, seed=3, protocol=protocol)
    stats = identify([condition], IdentificationSettings(bootstrap=0)).to_dict(0)["statistics"]
    assert stats["converged"], stats["optimizer"]


def test_joint_identification_shares_the_upper_disc():
    other = NOMINAL.replace(T_sl=0.2, T_cl=0.04, omega_sl=0.9, delta_sl=1.9, b_l=0.016)
    conds = [_condition("a", NOMINAL, seed=11), _condition("b", other, seed=12)]
    result = identify(conds, IdentificationSettings(bootstrap=50))
    for c, truth in enumerate((NOMINAL, other)):
        assert _within_tolerance(result.values[c], truth) == {}
    for name in IdentificationSettings().shared:
        assert result.values[0][name] == result.values[1][name]
    assert result.values[0]["T_sl"] != result.values[1]["T_sl"]


def test_a_parameter_the_data_cannot_determine_is_held_not_guessed():
    # Without runs at negative voltage the upper disc only ever slips forwards: its backward
    # levels enter no equation, so the asymmetries are held (symmetric), marked, and carry no
    # standard error; the forward levels they leave are estimated.
    protocol = Protocol(**{**{k: getattr(SMALL, k) for k in SMALL.__slots__},
                           "negative_staircase": False})
    cond = _condition("forward_only", NOMINAL, seed=3, protocol=protocol)
    result = identify([cond], IdentificationSettings(bootstrap=100))
    doc = result.to_dict(0)
    for name in ("dT_su", "db_u"):
        entry = doc["parameters"][name]
        assert entry["status"] == "undetermined"
        assert entry["value"] == 0.0 and entry["standard_error"] is None
        assert "negative direction" in entry["reason"] and "symmetric" in entry["held_at"]
        assert name in doc["undetermined"]
    assert doc["parameters"]["T_su"]["value"] == pytest.approx(NOMINAL.T_su + NOMINAL.dT_su,
                                                               rel=0.02)
    assert doc["parameters"]["b_u"]["value"] == pytest.approx(NOMINAL.b_u + NOMINAL.db_u,
                                                              rel=0.02)
    for name in ("J_u", "k_theta", "J_A", "T_sl", "T_cl", "b_l"):
        assert doc["parameters"][name]["value"] == pytest.approx(getattr(NOMINAL, name),
                                                                 rel=0.02), name
    assert not any("dT_su" in w or "db_u" in w for w in doc["warnings"])
    Parameters.from_dict(doc, name="forward_only")  # a valid model for the later stages


def _replace_angles(cond, name, make):
    """The condition under another name, every run's angles replaced by ``make(run, rng)``."""
    rng = np.random.default_rng(0)
    runs = []
    for r in cond.runs:
        theta_u, theta_l = make(r, rng)
        runs.append(dataclasses.replace(r, theta_u=theta_u, theta_l=theta_l))
    info = dataclasses.replace(cond.info, id=name)
    return Condition(info, tuple(runs))


def test_a_condition_that_cannot_support_the_fit_changes_nothing(nominal_condition):
    q = 2 * np.pi / 2000
    noise = _replace_angles(nominal_condition, "noise", lambda r, rng: (
        q * rng.integers(-3, 4, r.t.size), q * rng.integers(-3, 4, r.t.size)))
    frozen = _replace_angles(nominal_condition, "frozen", lambda r, rng: (
        np.full(r.t.size, 0.25), np.full(r.t.size, 1.5)))
    settings = IdentificationSettings(output_error=False, bootstrap=0)
    alone = identify([nominal_condition], settings)
    mixed = identify([noise, nominal_condition, frozen], settings)
    assert mixed.status == {"noise": "failed", "nominal": "joint", "frozen": "failed"}
    for c in (0, 2):
        doc = mixed.to_dict(c)
        assert doc["status"] == "failed" and "no motion" in doc["message"]
        assert "parameters" not in doc
    assert mixed.values[1] == alone.values[0]


def test_a_condition_inconsistent_with_the_others_is_identified_alone():
    # Three conditions of one set-up; the third's `known` motor constant is 10 % off (a
    # changed amplifier gain), which scales every torque it sees.
    other = NOMINAL.replace(T_sl=0.2, T_cl=0.04, omega_sl=0.9, delta_sl=1.9, b_l=0.016)
    conds = [_condition("a", NOMINAL, seed=21), _condition("b", other, seed=22)]
    wrong = _condition("c", NOMINAL, seed=23)
    wrong = Condition(dataclasses.replace(wrong.info, known={"k_m": 1.1 * NOMINAL.k_m}),
                      wrong.runs)
    result = identify([*conds, wrong], IdentificationSettings(output_error=False,
                                                               bootstrap=50))
    assert result.status == {"a": "joint", "b": "joint", "c": "alone"}
    assert "inconsistent" not in result.notes.get("a", "")
    doc = result.to_dict(2)
    assert doc["status"] == "identified" and "quarantined" in doc["estimated"]
    assert "differs from the other conditions" in doc["quarantine_reason"]
    # Alone, it is still identified, in its own (10 % too large) torque scale.
    assert result.values[2]["J_u"] == pytest.approx(1.1 * NOMINAL.J_u, rel=0.02)
    assert result.values[0]["J_u"] == pytest.approx(NOMINAL.J_u, rel=0.02)


def test_without_a_stribeck_drop_its_shape_is_held():
    flat = NOMINAL.replace(T_sl=0.06, T_cl=0.06, b_l=0.02)
    result = identify([_condition("flat", flat, seed=4)],
                      IdentificationSettings(output_error=False, bootstrap=50))
    doc = result.to_dict(0)
    for name in ("omega_sl", "delta_sl"):
        assert doc["parameters"][name]["status"] == "undetermined"
        assert "Stribeck" in doc["parameters"][name]["reason"]
    assert doc["parameters"]["T_sl"]["value"] == pytest.approx(0.06, abs=0.005)
    assert doc["parameters"]["T_cl"]["value"] == pytest.approx(0.06, abs=0.005)


def test_holding_repeats_until_no_direction_is_left_and_holds_the_stribeck_shape_whole(
        nominal_condition, monkeypatch):
    # As on flat friction beside a good condition: the shooting equations leave the Stribeck
    # shape open after stage 1 kept it, and with the shape held, another direction. Each is
    # held in turn (the shape as a pair) instead of failing the group after one round.
    from stickslip.identify import joint
    from stickslip.identify.identifiability import Direction

    seen = []

    def output_error(runs, names, cond_index, known, ee, settings, threads=1):
        held = set(ee.held[0])
        seen.append(held)
        open_ = ([Direction({("delta_sl", "0"): -0.8, ("omega_sl", "0"): 0.6}, 1e-12)]
                 if "delta_sl" not in held else
                 [Direction({("db_u", "shared"): 1.0}, 0.0)] if "db_u" not in held else [])
        return SimpleNamespace(undetermined=open_, parameters=lambda c: None)

    monkeypatch.setattr(joint, "fit_output_error", output_error)
    settings = IdentificationSettings(bootstrap=0)
    joint._identify_group([nominal_condition], {"nominal": [
        prepare_run("nominal", r, settings) for r in nominal_condition.runs]}, settings, None)
    assert [sorted(h) for h in seen] == [[], ["delta_sl", "omega_sl"],
                                         ["db_u", "delta_sl", "omega_sl"]]


def test_a_group_that_cannot_be_fitted_jointly_is_identified_member_by_member(
        nominal_condition, monkeypatch):
    from stickslip.identify import joint

    real = joint._identify_group

    def group(conditions, *args):
        if len(conditions) > 1:
            raise joint._Unidentifiable("the data do not determine the combination x")
        return real(conditions, *args)

    monkeypatch.setattr(joint, "_identify_group", group)
    twin = dataclasses.replace(nominal_condition,
                               info=dataclasses.replace(nominal_condition.info, id="twin"))
    result = identify([nominal_condition, twin],
                      IdentificationSettings(output_error=False, bootstrap=0))
    assert result.status == {"nominal": "alone", "twin": "alone"}
    assert all("joint fit failed" in result.notes[n] for n in ("nominal", "twin"))
    assert _within_tolerance(result.values[0], NOMINAL) == {}


def test_a_flat_condition_beside_a_good_one_spoils_neither(nominal_condition):
    # Stage 1 holds the flat condition's Stribeck shape; in the joint output-error fit the
    # good condition still fits its own, and the held pair is no direction of the fit.
    flat = NOMINAL.replace(T_sl=0.06, T_cl=0.06, b_l=0.02)
    result = identify([_condition("flat", flat, seed=4), nominal_condition],
                      IdentificationSettings(bootstrap=20))
    assert result.status == {"flat": "joint", "nominal": "joint"}
    doc = result.to_dict(0)
    assert {n for n in ("omega_sl", "delta_sl")
            if doc["parameters"][n]["status"] == "undetermined"} == {"omega_sl", "delta_sl"}
    assert _within_tolerance(result.values[1], NOMINAL) == {}


def test_a_scale_must_be_known():
    cond = _condition("n", NOMINAL, seed=1, protocol=Protocol(
        staircase_levels=(1.0,), staircase_dwell_s=5.0, negative_staircase=False,
        constant_u=(), steady_u_c=(1.0,), steady_duration_s=5.0))
    blind = Condition(ConditionInfo(id="n", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                                    lubricant="oil", known={"omega_sl": 1.4}), cond.runs)
    result = identify([blind])
    assert result.status == {"n": "failed"}
    assert "fixes no torque/inertia scale" in result.to_dict(0)["message"]
