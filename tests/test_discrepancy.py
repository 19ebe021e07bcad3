"""[discrepancy]: an effect hidden in virtual-set-up data must be named; none must give "none";
an effect outside the candidates must not get a wrong name.

Each dataset is small (20 runs) and made with one effect at a strength drawn from a range that
changes the diagram noticeably, a random seed and one of two protocols (:data:`PROTOCOLS`: the
shipped one, and one direction only with other encoders, sampling and no ``started_at``),
dealt over the effects, and each effect again in the other protocol. The draws come from one
generator seeded by ``STICKSLIP_TEST_SEED`` (default 2026, so CI is reproducible; set it to
another integer to draw new data); the seed, strength and protocol are in every failure
message.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import zlib

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from stickslip import discrepancy as D
from stickslip import experiment as X
from stickslip import rig
from stickslip.discrepancy import condition as DC
from stickslip.effects import REGISTRY
from stickslip.logs import Condition, ConditionInfo
from stickslip.model import NOMINAL
from stickslip.results import DIAGRAM_COLUMNS

SESSION_SEED = int(os.environ.get("STICKSLIP_TEST_SEED", "2026"))

#: Strength ranges that matter (they move E or the amplitudes by more than the experiment's
#: resolution), in the units of stickslip.rig.EFFECTS.
RANGES = {
    "position_friction": (0.05, 0.15),
    "frictional_memory": (0.08, 0.3),
    "frictional_memory_slip": (0.05, 0.3),  # a LuGre-type memory's slip angle [rad]
    "dwell_stiction": (0.15, 0.4),
    "thermal_drift": (0.015, 0.04),
    "string_damping": (0.002, 0.008),
    "motor_lag": (0.05, 0.2),
    # a friction curve outside eq. (4)'s form: drag 2-10 % of T_sl at 5 rad/s
    "quadratic_drag": (0.02 * NOMINAL.T_sl / 25, 0.1 * NOMINAL.T_sl / 25),
}

#: Datasets of an effect in another form of its law: label -> (effect, form).
FORMS = {"frictional_memory_slip": ("frictional_memory", "slip")}

#: 20 runs: the tests are over runs (held-out runs are the units), so fewer but longer runs
#: would cost power for the same data.
SMALL = rig.Protocol(staircase_levels=(0.5, 1.0, 1.5, 2.0, 3.0), staircase_dwell_s=10.0,
                     constant_u=(0.8, 2.0), constant_duration_s=30.0,
                     steady_u_c=(0.4, 0.9, 1.4, 1.9, 2.4, 2.9, 3.5, 4.3),
                     steady_duration_s=30.0, spin_up_s=5.0)
INFO = ConditionInfo(id="T", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                     lubricant="ondina oil 68", known={"k_m": NOMINAL.k_m}, notes="")


#: The protocols the hidden effects are tested in: ``A`` the shipped one (both directions,
#: 2000 counts/rev, 200 Hz, ``started_at``, one angle zero for all runs); ``B`` one direction
#: only, 1024 counts/rev, 250 Hz, no ``started_at`` (the upper disc's asymmetry then held, as
#: the identification marks it), incremental encoders reset at each run (a position ripple's
#: phase then differs between runs). Neither declares ``angle_zero``.
PROTOCOLS: dict[str, tuple[rig.Protocol, rig.Sensing]] = {
    "A": (SMALL, rig.Sensing()),
    "B": (dataclasses.replace(SMALL, negative_staircase=False, constant_u=(0.8, 2.0, 3.0)),
          rig.Sensing(counts_per_rev_upper=1024, counts_per_rev_lower=1024,
                      sample_rate_Hz=250.0, log_started_at=False, zero_per_run=True)),
}
#: Held in protocol B's fits (what its runs cannot determine).
HELD_ONE_DIRECTION = {"dT_su": 0.0, "db_u": 0.0}


def draw(effect: str, other: bool = False
         ) -> tuple[float, int, str, tuple[tuple[str, float], ...]]:
    """Strength, rig seed, protocol and further law fields of an effect's dataset: the
    protocols dealt over the effects at random, half each; ``other``: a second dataset of the
    effect, drawn apart, in the other protocol (so every effect is tested in both); a ripple
    once or twice per revolution."""
    rng = np.random.default_rng([SESSION_SEED, zlib.crc32(effect.encode()), *([1] * other)])
    lo, hi = RANGES.get(effect, (0.0, 0.0))
    strength, seed = float(rng.uniform(lo, hi)), int(rng.integers(0, 2**31))
    order = sorted(RANGES) + ["none"]
    dealt = np.random.default_rng(SESSION_SEED).permutation(len(order))
    k = int(dealt[order.index(effect)]) if effect in order else 0
    protocol = "AB"[(k + other) % 2]
    law = ((("ripple_order", float(rng.integers(1, 3))),) if effect == "position_friction"
           else ())
    return strength, seed, protocol, law


@functools.cache
def condition_with(effect: str, strength: float, seed: int, protocol: str = "A",
                   law: tuple[tuple[str, float], ...] = ()) -> Condition:
    proto, sensing = PROTOCOLS[protocol]
    name, form = FORMS.get(effect, (effect, ""))
    spec = rig.ConditionSpec(INFO, NOMINAL, rig.Effect(name, strength, law=law, form=form))
    runs = rig.record_condition(spec, sensing, proto, seed)
    return Condition(INFO, tuple(r.run for r in runs))


@functools.cache
def verdict_of(effect: str, other: bool = False) -> tuple[list[str], D.Diagnosis, str]:
    strength, seed, protocol, law = draw(effect, other)
    obs = D.observations(condition_with(effect, strength, seed, protocol, law), NOMINAL.k_m)
    # The shape start is deliberately off: the diagnosis must not need the truth.
    d = D.diagnose(obs, {"omega_sl": 1.0, "delta_sl": 1.5},
                   held=HELD_ONE_DIRECTION if protocol == "B" else None)
    where = (f"{effect} strength {strength:.4g}{''.join(f', {k} {v:g}' for k, v in law)}, "
             f"rig seed {seed}, protocol {protocol} (STICKSLIP_TEST_SEED={SESSION_SEED})")
    return d.verdict, d, where


#: Each effect in both protocols: its dealt one, and a second dataset in the other.
BOTH_PROTOCOLS = pytest.mark.parametrize("other", [False, True],
                                         ids=["dealt protocol", "other protocol"])


@BOTH_PROTOCOLS
@pytest.mark.parametrize("effect", [e for e in D.CANDIDATES])
def test_hidden_effect_is_named(effect, other):
    verdict, d, where = verdict_of(effect, other)
    tests = [(t.candidate, t.base, round(t.gain, 4), t.p_value) for t in d.tests]
    assert verdict == [effect], f"{where}: verdict {verdict}; tests {tests}"


@BOTH_PROTOCOLS
def test_no_effect_gives_none(other):
    verdict, d, where = verdict_of("none", other)
    assert verdict == ["none"], f"{where}: verdict {verdict}"


@BOTH_PROTOCOLS
def test_effect_outside_the_candidates_gets_no_wrong_name(other):
    verdict, d, where = verdict_of("motor_lag", other)
    assert not set(verdict) & set(D.CANDIDATES), f"{where}: verdict {verdict}"
    assert verdict in (["none"], ["unexplained"])


@BOTH_PROTOCOLS
def test_frictional_memory_is_named_in_the_rigs_form(other):
    """A time lag and a LuGre-type state (a memory that fades over a slip angle, breaking
    away from the static level) are both frictional memory: the held-out gain picks the rig's
    form, and its parameter is within 4 standard errors or 10 % of the rig's."""
    for label, form, key in (("frictional_memory", "lag", "memory_tau"),
                             ("frictional_memory_slip", "slip", "memory_slip")):
        verdict, d, where = verdict_of(label, other)
        strength = draw(label, other)[0]
        chosen = [t for t in d.tests if t.candidate == "frictional_memory" and t.significant]
        assert verdict == ["frictional_memory"] and chosen[0].form == form, (where, verdict)
        p = D.extension_parameters(d.extended)["frictional_memory"]
        assert abs(p[key] - strength) < max(4 * p[key + "_se"], 0.1 * strength), (where, p)


@pytest.mark.parametrize("effect, key, truth", [
    ("string_damping", "c_theta", lambda s: s),
    ("dwell_stiction", "dwell_gain", lambda s: s * NOMINAL.T_sl),
])
def test_fitted_extension_recovers_the_truth(effect, key, truth):
    """The named cause's parameter matches the rig's within 4 standard errors or 10 %."""
    _, d, where = verdict_of(effect)
    strength = draw(effect)[0]
    p = D.extension_parameters(d.extended)[effect]
    err = abs(p[key] - truth(strength))
    assert err < max(4 * p[key + "_se"], 0.1 * truth(strength)), (where, p)


@BOTH_PROTOCOLS
def test_position_friction_finds_the_ripple_order_and_its_phase_form(other):
    """As many harmonics of the angle as the held-out gain supports: the largest is the
    rig's ripple order; one phase for all runs where the angles share a zero (A), a phase per
    run where each run's encoders restart at 0 (B), found without the log saying so; the
    amplitude within 4 standard errors or 10 %."""
    verdict, d, where = verdict_of("position_friction", other)
    strength, _, protocol, law = draw("position_friction", other)
    p = D.extension_parameters(d.extended)["position_friction"]
    chosen = next(t for t in d.tests if t.candidate == "position_friction" and t.significant)
    assert verdict == ["position_friction"], where
    assert p["ripple_order"] == dict(law)["ripple_order"] and p["harmonics"] >= \
        p["ripple_order"], (where, p)
    assert chosen.per_run == (protocol == "B") == bool(p["phase_per_run"]), (where, p)
    assert abs(p["ripple"] - strength) < max(4 * p["ripple_se"], 0.1 * strength), (where, p)
    # Simulated, each run starts where its logged angle did, and with a phase per run each
    # (turning) run has its own phase of the largest harmonic.
    model, obs = D.simulation_model(d.fitter, d.extended, NOMINAL), d.fitter.obs
    ids = [r.run for r in obs.runs]
    assert model.start_angle_of_run == {i: obs.theta_l[obs.first[k]] for k, i in enumerate(ids)}
    offsets = REGISTRY["position_friction"].angle_offsets(d.extended)
    assert len(offsets) >= (obs.n_runs // 2 if chosen.per_run else 0)
    for k, offset in offsets.items():
        law = model.law_of_run(ids[k])
        assert law.ripple_phase == pytest.approx(p["ripple_order"] * offset)
        assert law.ripple == p["ripple"]


def test_an_index_channel_refers_every_run_to_the_mark():
    """Protocol B's encoders restart at 0 in each run, but the log has the lower encoder's
    index channel: the angles are referred to the mark, so one phase for every run is fitted,
    and it is the rig's (0 at the mark) within 0.1 rad."""
    strength, seed, _, law = draw("position_friction", other=True)
    protocol, sensing = PROTOCOLS["B"]
    spec = rig.ConditionSpec(INFO, NOMINAL, rig.Effect("position_friction", strength, law=law))
    runs = rig.record_condition(spec, dataclasses.replace(sensing, index_channel=True),
                                protocol, seed)
    obs = D.observations(Condition(INFO, tuple(r.run for r in runs)), NOMINAL.k_m)
    assert obs.angle_zero == "shared"
    d = D.diagnose(obs, {"omega_sl": 1.0, "delta_sl": 1.5}, held=HELD_ONE_DIRECTION)
    where = f"position_friction strength {strength:.4g}, rig seed {seed}, protocol B + index"
    p = D.extension_parameters(d.extended)["position_friction"]
    assert d.verdict == ["position_friction"] and not p["phase_per_run"], (where, p)
    assert abs(np.angle(np.exp(1j * p["ripple_phase"]))) < 0.1, (where, p)


def test_per_run_coefficients_are_solved_as_one_system():
    """The per-run solve (each run's own columns projected out of its rows) gives the one
    solve's solution."""
    rng = np.random.default_rng(SESSION_SEED)
    row_run = np.repeat(np.arange(5), 30)
    column_run = np.array([-1, -1, -1] + [k for k in range(5) for _ in range(2)])
    A = rng.normal(size=(row_run.size, column_run.size)) * rng.uniform(0.01, 100.0,
                                                                         column_run.size)
    A[:, 3:] *= (column_run[3:] == row_run[:, None])  # a run's columns live in its rows only
    A[:, 4] = 0.0  # and one of them in none (a run outside the fit)
    y = rng.normal(size=row_run.size)
    x = D.lstsq_per_run(A, y, row_run, column_run)
    assert_allclose(x, D.lstsq_scaled(A, y), rtol=1e-9, atol=1e-12)
    # A shared column the runs' own columns span (a break-away level where each run has one
    # break-away): the one solve's minimum norm, not an unbounded shared coefficient.
    spanned = A.copy()
    spanned[:, 2] = A[:, 3::2].sum(axis=1)
    assert_allclose(D.lstsq_per_run(spanned, y, row_run, column_run),
                    D.lstsq_scaled(spanned, y), rtol=1e-9, atol=1e-12)
    # With constraints active on the shared coefficients only, then on a run's own too.
    eye = np.eye(column_run.size)
    for own in ([], [5]):
        G = np.vstack([eye[:2], -eye[own]])
        h = np.concatenate([x[:2] + 0.1 / np.abs(A[:, :2]).max(axis=0), -x[own] + 1e-3])
        one = D.constrained_lstsq(A, y, G, h)
        assert np.all(G @ one >= h - 1e-12)
        assert_allclose(D.constrained_lstsq(A, y, G, h, (row_run, column_run)), one,
                        rtol=1e-7, atol=1e-10)


def test_gain_is_measured_on_the_diagram():
    """With memory hidden, the extended model reproduces the simulated experiment better than
    the nominal one, and the documents say so."""
    cond = condition_with("frictional_memory", *draw("frictional_memory"))
    held = HELD_ONE_DIRECTION if draw("frictional_memory")[2] == "B" else None
    measured = X.analyse_condition(cond)
    result = D.analyse(cond, NOMINAL, measured.table, measured.summary, None,
                       D.DiscrepancySettings(sweep_step=0.25), held=held)
    doc = result.document
    assert doc["verdict"] == ["frictional_memory"]
    before, after = doc["diagram_errors"]["before"], doc["diagram_errors"]["after"]
    assert after["rms_omega_max"] < 0.5 * before["rms_omega_max"]
    assert after["regime_agreement"] >= before["regime_agreement"] - 0.1
    held = doc["held_out_prediction"]
    assert held["extended"]["rms_omega_max"] < held["nominal"]["rms_omega_max"]
    # The extended model's diagram by path following, its lagged velocity an unknown.
    table, meta = result.extended_table, doc["extended_diagram"]
    assert meta["E"]["method"].startswith("path following") and meta["E"]["u_c"] is not None
    assert meta["friction_states"] == ["v_f"] and "section_v_f" in table
    assert (table.orbit == "stick_slip").any() and (table.kind == "equilibrium").any()
    assert "frictional memory" in doc["summary"]


def test_a_thermal_drift_beyond_the_linear_range_is_fitted_to_second_order():
    """A drift strong enough that friction is plainly nonlinear in the oil's heat (the rig's
    viscosity falls exponentially, by a factor e and more over a condition): the candidate's
    order 2 (Theta and Theta^2), nothing left for the generic terms, and a simulated law
    valid at every run's heat."""
    rng = np.random.default_rng([SESSION_SEED, zlib.crc32(b"strong thermal drift")])
    strength, seed = float(rng.uniform(0.15, 0.25)), int(rng.integers(0, 2**31))
    protocol = "AB"[int(rng.integers(0, 2))]
    where = (f"thermal_drift strength {strength:.4g}, rig seed {seed}, protocol {protocol} "
             f"(STICKSLIP_TEST_SEED={SESSION_SEED})")
    cond = condition_with("thermal_drift", strength, seed, protocol)
    d = D.diagnose(D.observations(cond, NOMINAL.k_m), {"omega_sl": 1.0, "delta_sl": 1.5},
                   held=HELD_ONE_DIRECTION if protocol == "B" else None)
    p = D.extension_parameters(d.extended)["thermal_drift"]
    assert d.verdict == ["thermal_drift"] and p["thermal_order"] == 2, (where, p)
    assert not d.residual_structure, (where, [(t.candidate, t.gain, t.p_value) for t in d.tests])
    model = D.simulation_model(d.fitter, d.extended, NOMINAL)
    assert {"d2_b_l", "d2_T_cl"} <= set(model.thermal), model.thermal
    for run in model.heat_of_run:
        law = model.law_of_run(run)
        assert law.T_cl >= 0 and law.b_l >= 0, (where, run, law)


def test_a_named_position_friction_is_simulated_by_sweeps():
    """Position friction named (with its phase per run in protocol B): its orbits are not
    periodic in the state, so the extended diagram comes from sweeps and says why; their
    steady states settle (a cycle repeats only to within the ripple) and E lies in the
    measured bracket, give or take the sweep's step."""
    strength, seed, protocol, law = draw("position_friction", other=True)
    cond = condition_with("position_friction", strength, seed, protocol, law)
    measured = X.analyse_condition(cond)
    step = 0.5
    result = D.analyse(cond, NOMINAL, measured.table, measured.summary, None,
                       D.DiscrepancySettings(sweep_step=step),
                       held=HELD_ONE_DIRECTION if protocol == "B" else None)
    doc, table = result.document, result.extended_table
    assert doc["verdict"] == ["position_friction"]
    meta = doc["extended_diagram"]
    assert "angle" in meta["why_not_path_following"]
    assert (table.kind == "unsettled").sum() <= 1, table[["branch", "kind", "u_c"]]
    lo, hi = doc["diagram_errors"]["after"]["E"]["measured_bracket"]
    assert lo - step <= meta["E"]["u_c"] <= hi + step, (meta["E"], lo, hi)


def test_protocols_are_both_tested():
    """Dealt over the effects, both protocols; and every effect in both."""
    assert {draw(e)[2] for e in D.CANDIDATES + ("none",)} == {"A", "B"}
    for e in (*D.CANDIDATES, "none", "motor_lag"):
        assert {draw(e)[2], draw(e, other=True)[2]} == {"A", "B"}, e


def test_a_friction_curve_outside_eq4_is_refined_not_named():
    """Quadratic drag, no missing cause: the flexible curve refines the nominal model (shape
    before physics), and neither a cause nor `unexplained` is said."""
    verdict, d, where = verdict_of("quadratic_drag")
    tests = [(t.candidate, t.base, round(t.gain, 4), t.p_value) for t in d.tests]
    assert d.curve_refined, f"{where}: tests {tests}"
    assert verdict == ["none"], f"{where}: verdict {verdict}; tests {tests}"


def test_eq4_data_need_no_curve():
    for effect in ("none", "frictional_memory", "dwell_stiction"):
        _, d, where = verdict_of(effect)
        assert not d.curve_refined, (where, d.curve_test.gain, d.curve_test.p_value)


def test_fits_on_all_runs_are_kept_and_standard_errors_computed_when_read():
    """A model fitted again on all runs is the fit kept, with its held-out sums (the curve's
    recheck fits the model selected before it); the standard errors of a fit asked for them
    are those of the same fit made afresh."""
    _, d, _ = verdict_of("frictional_memory")
    fitter, t = d.fitter, next(t for t in d.tests if t.candidate == "frictional_memory")
    assert fitter.fit(t.fit.model, covariance=True) is t.fit
    assert fitter.cross_validate(t.fit.model, d.settings.folds, t.fit.nl) is t.held_out
    fresh = fitter.fit(t.fit.model, np.ones(fitter.obs.n_runs, bool), covariance=True)
    assert fresh is not t.fit
    np.testing.assert_array_equal(fresh.covariance, t.fit.covariance)
    assert next(t for t in d.tests if t.candidate == "generic").fit.covariance is None


def test_breakaway_time_recovers_a_cubic_start():
    """A disc that starts as c (t - t_b)^3 after a stick, read by an encoder: the first count
    shows ~0.1 s after the break-away; the back-extrapolated time is within one sample
    interval of it with c known (as pooled over a condition), within half that delay with c
    fitted too."""
    from stickslip.discrepancy.observations import breakaway_time
    from stickslip.signals import quantise

    rng = np.random.default_rng(SESSION_SEED)
    step, dt = 2 * np.pi / 2000, 1 / 200
    t = np.arange(0.0, 3.0, dt)
    for _ in range(20):
        t_b, c = rng.uniform(1.0, 1.5), rng.uniform(0.2, 2.0)
        theta = 0.5 + np.where(t > t_b, c * np.clip(t - t_b, 0, None) ** 3, 0.0)
        q = quantise(theta, step, rng.uniform())
        s1 = int(np.flatnonzero(q != q[0])[0])
        delay = t[s1] - t_b
        ib, est, stopped, c_fit = breakaway_time(t, q, 0, s1, step)
        assert ib == s1 - 1 and stopped == 0.0
        assert abs(est - t_b) < 0.5 * delay, (t_b, c, est, delay)
        _, est, _, _ = breakaway_time(t, q, 0, s1, step, c)
        assert abs(est - t_b) < dt, (t_b, c, est, delay)


def test_breakaway_torque_is_read_without_the_encoder_delay():
    """Without an effect every break-away happens at T_sl: the torque read at the
    back-extrapolated time has no offset and does not grow with omega_u (read at the first
    count it would overshoot by a few % of T_sl, more the faster the string winds)."""
    _, d, where = verdict_of("none")
    bk = d.fitter.obs.breakaway
    torque = -NOMINAL.k_theta * bk.fixed["k_theta"]
    omega_u = np.abs(bk.fixed["nu"])
    assert abs(float(np.median(torque)) - NOMINAL.T_sl) < 0.005 * NOMINAL.T_sl, where
    assert abs(np.corrcoef(torque, omega_u)[0, 1]) < 0.5, where


def test_lag_filter_matches_the_first_order_response():
    """The lagged velocity of a step is 1 - exp(-t/tau) (the trapezoidal filter is exact to
    O(dt^2))."""
    obs = verdict_of("none")[1].fitter.obs
    step = np.zeros_like(obs.omega_l)
    k0, k1 = obs.first[1], obs.first[2]
    step[k0 + 10:k1] = 1.0
    lagged = obs.lag(step, 0.2)
    t = (np.arange(k1 - k0 - 10) + 0.5) * obs.dt[k0]
    assert np.max(np.abs(lagged[k0 + 10:k1] - (1 - np.exp(-t / 0.2)))) < 1e-3
    assert np.all(lagged[:k0] == 0.0)  # each run starts at rest


def test_zero_order_hold_reads_voltage_steps_without_bias():
    """A voltage step inside a window must not look like motor dynamics: with the held-voltage
    quadrature, a 'u_dot' term explains nothing in data without any lag."""
    fitter = verdict_of("none")[1].fitter
    obs = fitter.obs
    names, A, y = D.design(obs, D.Model(("generic",)), fitter.nominal.nl, fitter.ref)
    w = fitter.weights["upper"]
    base = [n for n in names if not n.startswith("g_")]

    def sse(cols):
        M = A["upper"][:, [names.index(c) for c in cols]] * w
        s = np.linalg.norm(M, axis=0)
        s[s == 0] = 1.0
        x = np.linalg.lstsq(M / s, y["upper"] * w, rcond=None)[0]
        return float(np.sum((M / s @ x - y["upper"] * w) ** 2))

    drop = 1 - sse(base + ["g_upper_u_dot"]) / sse(base)
    assert drop < 0.01, drop


def test_heat_proxy_cools_over_pauses():
    obs = verdict_of("none")[1].fitter.obs
    power = np.ones_like(obs.t)
    heat = obs.heat(power, 600.0)
    assert math.isclose(float(np.mean(heat)), 1.0)
    k = obs.first[1]
    gap = obs.t[k] - obs.t[k - 1]
    assert gap > 60.0  # the rig pauses between runs
    # Across the pause the state decays, then the power heats it again.
    assert heat[k] < heat[k - 1]


# -- any lab's logs: friction without a Stribeck drop, runs in one direction only ---------------
#: Friction without a Stribeck drop (T_sl = T_cl): no stick-slip, the discs near equilibrium.
FLAT = NOMINAL.replace(T_sl=NOMINAL.T_cl, name="flat")
#: A lab without negative-voltage runs: the upper disc only ever slips forwards.
ONE_DIRECTION = dataclasses.replace(SMALL, negative_staircase=False)
#: The identification's entries for what such data do not determine (params.json).
UNDETERMINED = {n: {"value": 0.0, "unit": "N m" if n == "dT_su" else "N m s/rad",
                    "status": "undetermined", "held_at": "default (symmetric friction)",
                    "reason": "no slip of the upper disc in the negative direction in any run",
                    "standard_error": None, "ci95": None} for n in ("dT_su", "db_u")}


@functools.cache
def flat_verdict() -> tuple[D.Diagnosis, str]:
    seed = draw("flat")[1]
    spec = rig.ConditionSpec(INFO, FLAT, rig.Effect("none", 0.0))
    cond = Condition(INFO, tuple(r.run for r in rig.record_condition(spec, rig.Sensing(), SMALL,
                                                                      seed)))
    d = D.diagnose(D.observations(cond, NOMINAL.k_m), {"omega_sl": 1.0, "delta_sl": 1.5})
    return d, f"flat friction, rig seed {seed} (STICKSLIP_TEST_SEED={SESSION_SEED})"


def test_flat_friction_without_effect_gives_none():
    """No Stribeck drop, nothing hidden: the verdict is none (no false `unexplained`), the shape
    is held and said to be, and the lower disc's scale is not shrunk."""
    d, where = flat_verdict()
    tests = [(t.candidate, t.base, round(t.gain, 4), t.p_value) for t in d.tests]
    assert d.verdict == ["none"], f"{where}: verdict {d.verdict}; tests {tests}"
    assert d.fitter.held["omega_sl"]["source"] == "design", (where, d.fitter.held)
    assert "Stribeck drop" in d.fitter.held["delta_sl"]["reason"]
    v = d.fitter.values(d.nominal)
    for name in ("k_theta", "J_A", "T_cl"):
        assert abs(v[name] / getattr(FLAT, name) - 1) < 0.01, (where, name, v[name])


@pytest.fixture(scope="module")
def one_direction(tmp_path_factory):
    """Memory hidden in logs without negative-voltage runs, ``dT_su``, ``db_u`` held as the
    identification marks them in params.json, analysed with the simulator replaced by a
    recorder of the models it is handed (the measured experiment stands in for their
    simulations); the result, the models handed, where, and the condition."""
    strength, seed, _, _ = draw("frictional_memory")
    spec = rig.ConditionSpec(INFO, NOMINAL, rig.Effect("frictional_memory", strength))
    cond = Condition(INFO, tuple(r.run for r in rig.record_condition(
        spec, rig.Sensing(), ONE_DIRECTION, seed)))
    measured = X.analyse_condition(cond)
    identified = NOMINAL.replace(dT_su=0.0, db_u=0.0)
    params_json = identified.to_documented_dict()
    params_json["parameters"].update(UNDETERMINED)
    path = tmp_path_factory.mktemp("one_direction") / "params.json"
    path.write_text(json.dumps(params_json))
    held = D.undetermined_parameters(path)
    handed: list[D.SimulationModel] = []

    def simulated_experiment(model, condition, settings=None):
        handed.append(model)
        return measured

    def extended_diagram(model, continuation, u_top, step):
        handed.append(model)
        return pd.DataFrame(columns=DIAGRAM_COLUMNS), {"E": {"u_c": None}, "model": ""}

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(DC, "simulated_experiment", simulated_experiment)
        mp.setattr(DC, "extended_diagram", extended_diagram)
        result = D.analyse(cond, identified, measured.table, measured.summary, None,
                           D.DiscrepancySettings(), held=held)
    where = (f"one direction, frictional_memory {strength:.4g}, rig seed {seed} "
             f"(STICKSLIP_TEST_SEED={SESSION_SEED})")
    return result, handed, where, cond


def test_one_direction_holds_the_asymmetry_and_simulates_only_valid_models(one_direction):
    result, handed, where, _ = one_direction
    doc = result.document
    for name in ("dT_su", "db_u"):
        assert doc["held"][name]["source"] == "params.json", (where, doc["held"])
        for fit in ("nominal_refit", "extended_fit"):
            assert doc[fit][name] == {"value": 0.0, "standard_error": None, "status": "held"}
        for t in result.diagnosis.tests:  # every model of the forward selection
            assert result.diagnosis.fitter.values(t.fit)[name] == 0.0, (where, t.candidate)
    # identified, held-out nominal; with a cause named the extended model (runs, diagram) and
    # its held-out fit
    assert len(handed) == (5 if result.diagnosis.causes else 2), (where, doc["simulations"])
    for model in handed:
        p = model.params
        assert abs(p.dT_su) <= p.T_su and abs(p.db_u) <= p.b_u, (where, p)
        assert min(p.J_u, p.J_A, p.k_theta) > 0 and min(p.T_sl, p.T_cl, p.b_l) >= 0, (where, p)
        for run in model.heat_of_run or [""]:  # (thermal drift: each run's friction)
            law = model.law_of_run(run)
            assert law.T_sl >= 0 and law.T_cl >= 0 and law.b_l >= 0, (where, law)
    assert all(s["simulated"] for s in doc["simulations"].values()), doc["simulations"]
    assert result.diagnosis.verdict == ["frictional_memory"], (where, doc["summary"])


def test_one_direction_design_finds_the_asymmetry_on_its_own(one_direction):
    """Without params.json's entries the stage itself finds that the data do not determine
    ``dT_su``, ``db_u`` (identical columns) and holds them, symmetric."""
    result, _, where, _ = one_direction
    fitter = D.Fitter(result.diagnosis.fitter.obs, {"omega_sl": 1.0, "delta_sl": 1.5})
    for name in ("dT_su", "db_u"):
        entry = fitter.held[name]
        assert entry["source"] == "design" and entry["value"] == 0.0, (where, entry)
        assert "singular value" in entry["reason"], entry
    assert fitter.identifiability["smallest_singular_values"][-1] >= D.SINGULAR_THRESHOLD


def test_figures_are_drawn_from_the_result_files(one_direction, tmp_path):
    """What the figures show is in the result files (one evidence row per equation, the time
    series of each source), and the figures are drawn from those files alone."""
    from stickslip.discrepancy import evidence as E
    from stickslip.report import discrepancy as R
    from stickslip.report.style import save_figure

    result, _, where, condition = one_direction
    paths = {k: tmp_path / f"{k}.csv" for k in ("evidence", "timeseries")}
    D.write_outputs(result, str(tmp_path / "discrepancy.json"), str(tmp_path / "ext.csv"))
    E.write_figure_data(result, condition, paths["evidence"], paths["timeseries"])
    doc = json.loads((tmp_path / "discrepancy.json").read_text())
    evidence, series = E.read_evidence(paths["evidence"]), E.read_timeseries(paths["timeseries"])
    assert list(evidence.columns) == list(E.EVIDENCE_COLUMNS)
    equations = evidence[evidence.block != "location"]  # (rows of where the unexplained lives)
    assert equations.block.value_counts().to_dict() == {b: n for b, n in doc["equations"].items()
                                                        if n}, where
    assert set(equations.phase) <= set(D.PHASES), where
    assert set(evidence.evidence_for) == {result.diagnosis.causes[0]}
    assert set(series.source) == set(E.TIMESERIES_SOURCES), where
    extended = pd.read_csv(tmp_path / "ext.csv")
    # a stand-in identified diagram and experiment: one equilibrium, one periodic orbit
    table = pd.DataFrame([
        {"branch": "eq", "kind": "equilibrium", "u_c": 3.0, "omega_max": 4.0, "omega_min": 4.0,
         "omega_eq": 4.0, "period": math.nan, "stable": True, "orbit": "", "label": ""},
        {"branch": "p1", "kind": "periodic", "u_c": 1.0, "omega_max": 2.5, "omega_min": 0.0,
         "omega_eq": math.nan, "period": 3.0, "stable": True, "orbit": "stick_slip",
         "label": ""}]).reindex(columns=list(DIAGRAM_COLUMNS))
    measured = pd.DataFrame({"u_c": [1.0, 3.0], "regime": ["stick_slip", "equilibrium"],
                             "omega_mean": [1.0, 4.0], "omega_max": [2.4, 4.0],
                             "omega_min": [0.0, 4.0], "period": [3.1, math.nan]})
    for name, fig in (("evidence", R.plot_evidence(doc, evidence)),
                      ("diagram", R.plot_before_after(doc, extended, table, {}, measured)),
                      ("timeseries", R.plot_timeseries_comparison(doc, series))):
        save_figure(fig, tmp_path / f"{name}.png")
        assert (tmp_path / f"{name}.png").stat().st_size > 0


def test_a_model_that_cannot_be_valid_is_not_simulated(one_direction):
    """A fit with no valid model near it is reported, not raised."""
    result, _, _, _ = one_direction
    d = result.diagnosis
    bad = dataclasses.replace(d.nominal, physical={**d.nominal.physical, "J_A": -0.01})
    model, reason = D.valid_model(d.fitter, bad, NOMINAL, [])
    assert model is None and "J_A" in reason and "must be > 0" in reason


def test_constrained_least_squares_is_exact():
    """Against scipy's bounded least squares on box constraints, and the forward/backward
    levels of a level seen in one direction only (identical columns)."""
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(SESSION_SEED)
    for _ in range(50):
        A = rng.normal(size=(40, 5)) * rng.uniform(0.01, 100.0, 5)
        y = rng.normal(size=40)
        lb = rng.normal(size=5) * 0.05
        ub = lb + rng.uniform(0.01, 0.2, 5)
        G, h = np.vstack([np.eye(5), -np.eye(5)]), np.concatenate([lb, -ub])
        x = D.constrained_lstsq(A, y, G, h)
        ref = lsq_linear(A, y, bounds=(lb, ub), method="bvls", tol=1e-14).x
        assert np.all(G @ x >= h)
        assert np.sum((A @ x - y) ** 2) <= np.sum((A @ ref - y) ** 2) * (1 + 1e-7)
    one_way = np.ones((4, 2))  # T_su and dT_su columns when every window slips forwards
    x = D.constrained_lstsq(one_way, np.full(4, 0.4), np.array([[1, 1], [1, -1.0]]),
                            np.zeros(2))
    assert abs(x[1]) <= x[0] and math.isclose(x.sum(), 0.4)


# -- where the unexplained lives (stickslip.discrepancy.localization) ---------------------------
def test_motor_lag_is_located_in_the_upper_equation_at_voltage_steps():
    """Motor lag is not a candidate: the location must point at the upper disc's equation, at
    the voltage steps, following du/dt, and so at the motor. (Located on the generic test
    even if it were not significant at the drawn strength: ``require_significance``.)"""
    _, d, where = verdict_of("motor_lag")
    generic = next(t for t in d.tests if t.candidate == "generic")
    loc = D.locate(d, require_significance=generic.significant)
    detail = (where, loc.reason, loc.phase_reason, loc.signal_reason, loc.blocks,
              loc.phases.get("upper"), loc.signals.get("upper"))
    assert loc.decided and loc.equation == "upper", detail
    assert loc.phase == "voltage_step", detail
    step = loc.phases["upper"]["voltage_step"]
    assert step["rms_ratio"] > 1.5 and step["improvement_share"] > 2 * step["row_share"], detail
    assert loc.signal == "u_dot" and loc.rig_part == "motor", detail
    assert "upper disc's equation" in loc.sentence and "voltage steps" in loc.sentence
    assert "motor" in loc.sentence and "du/dt" in loc.sentence, loc.sentence
    # the shares are shares: of all blocks, and within each block over its phases
    shares = [e["improvement_share"] for e in loc.blocks.values()]
    assert math.isclose(sum(shares), 1.0, rel_tol=1e-9), shares
    for b, table in loc.phases.items():
        assert sum(e["equations"] for e in table.values()) == loc.blocks[b]["equations"]
        assert math.isclose(sum(e["improvement_share"] for e in table.values()), 1.0,
                            rel_tol=1e-9), (b, table)
    assert loc.signals["upper"]["u"] is None  # the upper equation's scale (k_m u)


def test_location_is_written_and_drawn(tmp_path):
    """The location goes into discrepancy.json's entry and the evidence CSV's rows of block
    ``location``, and the figure and the section are drawn from those files alone."""
    from stickslip.discrepancy import evidence as E
    from stickslip.report import discrepancy as R
    from stickslip.report.style import save_figure
    from stickslip.results import to_jsonable

    _, d, where = verdict_of("motor_lag")
    loc = D.locate(d, require_significance=False)
    doc = json.loads(json.dumps(to_jsonable({
        "condition": "T", "verdict": d.verdict, "summary": "s",
        "tests": [t.to_dict(d.settings.alpha, d.settings.min_gain) for t in d.tests],
        "nominal_refit": {n: {"value": v} for n, v in d.fitter.values(d.nominal).items()},
        "location": loc.to_dict()})))
    result = DC.ConditionDiscrepancy(doc, d, None, {}, loc)
    path = tmp_path / "evidence.csv"
    E.evidence_table(result).to_csv(path, index=False)
    evidence = E.read_evidence(path)
    rows = evidence[evidence.block == "location"]
    assert set(rows.aspect) == {"equation", "phase", "signal"}, where
    located = rows[(rows.aspect == "equation") & (rows.of_block == doc["location"]["equation"])]
    assert located.improvement_share.iloc[0] == max(rows[rows.aspect == "equation"]
                                                    .improvement_share), where
    fig = R.plot_evidence(doc, evidence)
    assert len(fig.axes) == 4
    save_figure(fig, tmp_path / "evidence.png")
    figs = {k: tmp_path / "evidence.png" for k in ("evidence", "diagram", "timeseries")}
    section = R.report_section({"T": (doc, figs)})
    from stickslip.report.html import paragraph

    assert paragraph(doc["location"]["sentence"]) in section.subsections[0].blocks, where


def test_phase_classification_of_a_hand_made_run():
    """One run of 2 s at 100 Hz: the voltage on from 0 at its start and stepped at sample 150,
    the lower disc stuck on samples 50-79 (stick start 50, break-away 79), its speed reversed
    on samples 115-125; windows of 0.1 s (11 samples)."""
    from types import SimpleNamespace

    from stickslip.discrepancy import localization as L

    n = 200
    t = np.arange(n) * 0.01
    u = np.where(np.arange(n) < 150, 1.0, 2.0)
    rest = np.zeros(n, bool)
    rest[50:80] = True
    omega_l = np.where(rest, 0.0, 1.0)
    omega_l[115:126] = -1.0
    run = SimpleNamespace(t=t, u=u, rest_l=rest)
    obs = SimpleNamespace(runs=[run], first=np.array([0]), omega_u=np.ones(n), omega_l=omega_l)
    ev = L.events(obs, 0.1)
    assert list(ev.steps) == [0, 150] and list(ev.breakaways) == [79]
    assert list(ev.stick_starts) == [50] and list(ev.reversal) == [115, 126]
    assert set(ev.window) == {11}
    expected = {2: "voltage_step",  # the motor comes on at sample 0
                10: "slip", 40: "approach_to_stick", 60: "stick", 75: "breakaway",
                82: "breakaway", 100: "slip", 118: "reversal", 130: "reversal",
                145: "voltage_step", 152: "voltage_step", 160: "slip"}
    i0 = np.array(list(expected))
    got = L.classify_windows(i0, i0 + 10, ev)
    assert dict(zip(expected, got, strict=True)) == expected
    assert list(L.classify_breakaways(np.array([79, 152]), ev)) == ["breakaway", "voltage_step"]
    quiet = SimpleNamespace(runs=[SimpleNamespace(t=t, u=np.zeros(n), rest_l=np.zeros(n, bool))],
                            first=np.array([0]), omega_u=np.ones(n), omega_l=np.ones(n))
    assert set(L.absent_phases(quiet, 0.1)) == {"voltage_step", "breakaway",
                                                 "approach_to_stick", "stick", "reversal"}
    # a phase is named only on enough rows holding enough of the improvement
    few = np.array(["voltage_step"] * 3 + ["slip"] * 30)
    base = np.ones(few.size)
    base[:3] = 5.0
    phase, why = L.name_phase(L.phase_table(few, base, np.ones(few.size)))
    assert phase is None and f"at least {L.MIN_PHASE_ROWS} equations" in why
    many = np.array(["voltage_step"] * 12 + ["slip"] * 100)
    base = np.ones(many.size)
    base[:12] = 5.0
    assert L.name_phase(L.phase_table(many, base, np.ones(many.size)))[0] == "voltage_step"


def test_location_says_when_it_cannot_decide(monkeypatch):
    """Nothing significant, no generic test, too few equations, no voltage steps: a reason,
    never an exception."""
    from stickslip.discrepancy import localization as L

    _, none, _ = verdict_of("none")
    loc = D.locate(none)
    assert not loc.decided and "not significant" in loc.reason and loc.reason in loc.sentence
    D.locate(none, require_significance=False).to_dict()  # any Diagnosis: numbers, no raise
    _, lag, where = verdict_of("motor_lag")
    no_generic = dataclasses.replace(lag, tests=[t for t in lag.tests
                                                 if t.candidate != "generic"])
    assert "not run" in D.locate(no_generic).reason
    with monkeypatch.context() as mp:
        mp.setattr(L, "MIN_ROWS", 10**6)
        loc = D.locate(lag, require_significance=False)
        assert not loc.decided and "fewer than" in loc.reason, (where, loc.reason)
    with monkeypatch.context() as mp:
        mp.setattr(L, "STEP_MIN_V", math.inf)  # as if the voltage never stepped
        loc = D.locate(lag, require_significance=False)
        assert "voltage_step" in loc.absent and loc.phase != "voltage_step", where
        assert "voltage_step" not in loc.phases["upper"], where


def test_shared_parameters_are_pooled_only_where_the_conditions_agree():
    """A lag named in several conditions: pooled by inverse variance when the estimates agree
    (homogeneity test), not when they differ, undecided when named once."""
    from stickslip.discrepancy.pooling import pool_shared

    def doc(verdict, tau=None, se=None):
        ext = {"frictional_memory": {"memory_tau": tau, "memory_tau_se": se}} if tau else {}
        return {"verdict": verdict, "settings": {"alpha": 1e-3}, "extension": ext}

    memory = ["frictional_memory"]
    taus, ses = [0.150, 0.1515, 0.149], [0.001, 0.001, 0.002]
    agree = pool_shared({c: doc(memory, t, s) for c, t, s in zip("abc", taus, ses, strict=True)})
    e = agree["causes"]["frictional_memory"]["memory_tau"]
    w = 1 / np.square(ses)
    assert e["consistent"] and e["dof"] == 2 and e["conditions"] == ["a", "b", "c"]
    assert_allclose(e["pooled"], np.sum(w * taus) / np.sum(w))
    assert_allclose(e["pooled_standard_error"], 1 / np.sqrt(np.sum(w)))
    differ = pool_shared({"a": doc(memory, 0.10, 0.001), "b": doc(memory, 0.15, 0.001)})
    e = differ["causes"]["frictional_memory"]["memory_tau"]
    assert not e["consistent"] and e["pooled"] is None and e["p_value"] < 1e-3
    assert "differs" in e["sentence"]
    once = pool_shared({"a": doc(memory, 0.15, 0.001), "b": doc(["none"])})
    assert once["causes"]["frictional_memory"]["memory_tau"]["decided"] is False
