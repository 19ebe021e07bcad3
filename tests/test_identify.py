"""Identification on virtual-set-up data with known truth."""

import json

import numpy as np
import pytest

from stickslip.identify import (
    FIT_NAMES,
    IdentificationSettings,
    encoder_quantum,
    identify,
    stick_mask,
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


def test_encoder_quantum_is_found_when_no_single_count_step_occurs():
    q = 2 * np.pi / 2000
    rng = np.random.default_rng(0)
    counts = np.cumsum(rng.integers(2, 6, 500))  # never a one-count increment
    assert encoder_quantum(counts * q + 0.3) == pytest.approx(q, rel=1e-9)


def test_stick_phases_are_found_from_quantised_angles(nominal_condition):
    run = next(r for r in nominal_condition.runs if r.run == "ss_02_rest")
    q = encoder_quantum(run.theta_l)
    rest = stick_mask(run.t, run.theta_l, q, 0.1)
    truth = simulate(NOMINAL, run.u_c, run.t)  # the rig without sensing (noise aside)
    # A disc that starts to slip shows it only once it has moved by a count: the boundaries are
    # resolved to a fraction of a second, everything else must agree.
    switches = truth.switches.t[truth.switches.disc == "lower"].to_numpy()
    far = np.min(np.abs(run.t[:, None] - switches[None, :]), axis=1) > 0.3
    assert np.mean(rest[far] == (truth.mode_l[far] == 0)) > 0.995
    assert rest.any() and (~rest).any()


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
    # params.json reads back as a parameter set (what later stages do).
    back = Parameters.from_dict(json.loads(json.dumps(doc)), name="nominal")
    assert back.T_sl == pytest.approx(result.values[0]["T_sl"])


def test_joint_identification_shares_the_upper_disc():
    other = NOMINAL.replace(T_sl=0.2, T_cl=0.04, omega_sl=0.9, delta_sl=1.9, b_l=0.016)
    conds = [_condition("a", NOMINAL, seed=11), _condition("b", other, seed=12)]
    result = identify(conds, IdentificationSettings(bootstrap=50))
    for c, truth in enumerate((NOMINAL, other)):
        assert _within_tolerance(result.values[c], truth) == {}
    for name in IdentificationSettings().shared:
        assert result.values[0][name] == result.values[1][name]
    assert result.values[0]["T_sl"] != result.values[1]["T_sl"]


def test_a_parameter_the_data_cannot_determine_is_flagged():
    # Without runs at negative voltage the upper disc's asymmetry is only seen as a sum.
    protocol = Protocol(**{**{k: getattr(SMALL, k) for k in SMALL.__slots__},
                           "negative_staircase": False})
    cond = _condition("forward_only", NOMINAL, seed=3, protocol=protocol)
    result = identify([cond], IdentificationSettings(bootstrap=100))
    text = " ".join(result.warnings[0])
    assert "dT_su" in text and ("poorly determined" in text or "correlated" in text)


def test_a_scale_must_be_known():
    cond = _condition("n", NOMINAL, seed=1, protocol=Protocol(
        staircase_levels=(1.0,), staircase_dwell_s=5.0, negative_staircase=False,
        constant_u=(), steady_u_c=(1.0,), steady_duration_s=5.0))
    blind = Condition(ConditionInfo(id="n", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                                    lubricant="oil", known={"omega_sl": 1.4}), cond.runs)
    with pytest.raises(ValueError, match="fixes no torque/inertia scale"):
        identify([blind])
