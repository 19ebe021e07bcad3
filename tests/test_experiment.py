"""The experimental bifurcation diagram (stickslip.experiment) against the noiseless truth.

Small conditions are recorded on the virtual set-up (stickslip.rig) with the nominal model and no
hidden effect; the truth is the same true model (``Effect.apply``) simulated without noise at
0.5 ms, long enough to have settled. Regimes must agree exactly; extremes, equilibrium speeds and
periods within the sensing resolution that the analysis reports for the run (``omega_resolution``,
``period_resolution``); the stick fraction between the exact fraction of time at rest and the
fraction of time within 2.5 encoder counts of the stick position (what a plateau of the reading
can include). Robustness: 100 Hz and 1 kHz, a 500 counts/rev encoder, 20 mV amplifier noise, a
noisy logged voltage, non-uniform sampling, continuous (unquantised) angles, negative voltages;
runs too short to settle report ``settled = False`` with a reason. Short records: a transient
that still decays at the end of the record is an extrapolated equilibrium whose decay rate is
-Re lambda of the model's linearisation (stickslip.thresholds.jacobian) at the model's
equilibrium, never a cycle; synthetic signals with a known envelope for a converging cycle, a
growing oscillation and one whose decay is not measurable.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from stickslip.experiment import (
    TIMESERIES_COLUMNS,
    ConditionExperiment,
    ExperimentSettings,
    analyse_condition,
    analyse_run,
    choose_timeseries,
    experiment_table,
    last_change_index,
    read_table,
    read_timeseries,
    summarise,
    timeseries_table,
    write_outputs,
)
from stickslip.logs import Condition, ConditionInfo, Run
from stickslip.model import NOMINAL
from stickslip.report import Section
from stickslip.report import experiment as report_experiment
from stickslip.report.experiment import (
    experiment_section,
    plot_measured_diagram,
    plot_periods,
    plot_timeseries,
)
from stickslip.report.style import save_figure
from stickslip.results import EXPERIMENT_COLUMNS
from stickslip.rig import ConditionSpec, Effect, Protocol, Sensing, record_condition
from stickslip.signals import angle_step, rest_mask, velocity_resolution
from stickslip.simulate import State, VoltageSchedule, simulate
from stickslip.thresholds import equilibrium_branch, jacobian

#: Relative error of a number written with six significant digits (``%.6g``: the result files).
SIX_DIGITS = 5e-6 * (1 + 1e-9)

INFO = ConditionInfo(id="exp", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                     lubricant="ondina oil 68", known={"k_m": NOMINAL.k_m})
SPEC = ConditionSpec(INFO, NOMINAL, Effect())
#: stuck, stick-slip, stick-slip, co-existence (stick-slip from rest, equilibrium spun up),
#: equilibrium; all runs 60 s after the last change of u, as in the shipped data.
VOLTAGES = (0.05, 1.0, 2.4, 3.8, 4.5)
EXPECTED = {0.05: ("stuck", "stuck"), 1.0: ("stick_slip", "stick_slip"),
            2.4: ("stick_slip", "stick_slip"), 3.8: ("stick_slip", "equilibrium"),
            4.5: ("equilibrium", "equilibrium")}


def protocol(voltages=VOLTAGES, duration=60.0) -> Protocol:
    return Protocol(staircase_levels=(0.5,), staircase_dwell_s=2.0, constant_u=(),
                    steady_u_c=tuple(voltages), steady_duration_s=duration, spin_up_u=6.0,
                    spin_up_s=8.0, pause_s=60.0)


def record(sensing=None, voltages=VOLTAGES, duration=60.0, seed=5, spec=SPEC) -> list[Run]:
    runs = record_condition(spec, sensing or Sensing(), protocol(voltages, duration), seed)
    return [r.run for r in runs]


def steady(runs: list[Run]) -> list[Run]:
    return [r for r in runs if r.purpose == "steady_state"]


_TRUTH: dict[tuple, dict] = {}


def truth(u_c: float, start: str, sensing: Sensing, q: float, spec=SPEC) -> dict:
    """The steady state of the noiseless true model under the run's (DAC-quantised) schedule."""
    key = (u_c, start, sensing.u_quantum, q, spec.effect)
    if key in _TRUTH:
        return _TRUTH[key]
    params, lower = spec.effect.apply(spec.params)
    prot = protocol()

    def dac(v):
        return float(np.round(v / sensing.u_quantum) * sensing.u_quantum)

    if start == "rest":
        schedule, t_step = VoltageSchedule.steps([0.0], [dac(u_c)]), 0.0
    else:
        schedule = VoltageSchedule.steps([0.0, prot.spin_up_s], [dac(prot.spin_up_u), dac(u_c)])
        t_step = prot.spin_up_s
    t = np.arange(0.0, t_step + 360.0, 5e-4)
    res = simulate(params, schedule, t, lower=lower, initial=State(z_l=(0.0,) * lower.n_states))
    keep = t >= t_step + 240.0
    tt, w, th, mode = t[keep], res.omega_l[keep], res.theta_l[keep], res.mode_l[keep]
    if (mode == 0).all():
        out = {"regime": "stuck", "omega_mean": 0.0}
    elif np.ptp(w) < 1e-5 * max(1.0, abs(w.mean())):
        out = {"regime": "equilibrium", "omega_mean": float(w.mean())}
    else:
        sw = res.switches
        lower_sw = sw[(sw.disc == "lower") & (sw.t >= tt[0])]
        breaks = lower_sw[lower_sw.from_mode == 0].t.to_numpy()
        assert breaks.size >= 3, "the truth helper expects stick-slip cycles here"
        maxima, minima, stick, band = [], [], [], []
        for a, b in zip(breaks[:-1], breaks[1:], strict=True):
            cyc = (tt >= a) & (tt < b)
            maxima.append(w[cyc].max())
            minima.append(w[cyc].min())
            # The stick phase that ends at b, and the time around it within 2.5 counts of its
            # angle (creep into and out of the stick included).
            i_b = int(np.searchsorted(tt, b))
            rest = np.flatnonzero(mode[:i_b] != 0)
            i_s = int(rest[-1]) + 1
            stick.append((b - tt[i_s]) / (b - a))
            near = np.abs(th - th[i_s]) <= 2.5 * q
            lo, hi = i_s, i_b
            while lo > 0 and near[lo - 1]:
                lo -= 1
            while hi < th.size - 1 and near[hi + 1]:
                hi += 1
            band.append((tt[hi] - tt[lo]) / (b - a))
        out = {"regime": "stick_slip", "omega_max": float(np.mean(maxima)),
               "omega_min": float(np.mean(minima)), "period": float(np.mean(np.diff(breaks))),
               "stick_fraction": float(np.mean(stick)), "stick_band": float(np.mean(band))}
    _TRUTH[key] = out
    return out


def check_against_truth(runs: list[Run], sensing: Sensing, spec=SPEC) -> pd.DataFrame:
    """Every steady-state run against the truth; returns the errors (for the messages)."""
    q = 2 * np.pi / sensing.counts_per_rev_lower
    # One set-up, one pair of encoders: their steps from all runs (as analyse_condition does),
    # so that a run in which the lower disc never moves still has its resolution.
    steps = (angle_step([r.theta_l for r in runs]), angle_step([r.theta_u for r in runs]))
    rows = []
    for run in steady(runs):
        st = analyse_run(run, angle_steps=steps)
        tr = truth(run.u_c, run.start, sensing, q, spec)
        where = f"{run.run} (u_c = {run.u_c} V, {run.start}): {st.settle_reason}"
        assert st.settled, where
        assert st.regime == tr["regime"], where
        res = st.resolution
        assert res.quantised and res.angle_step == pytest.approx(q, rel=1e-4), where
        assert abs(st.omega_mean - tr["omega_mean"]) <= res.velocity if "omega_mean" in tr \
            else True, where
        if tr["regime"] == "stick_slip":
            errors = {"max": st.omega_max - tr["omega_max"], "min": st.omega_min - tr["omega_min"],
                      "period": st.period - tr["period"]}
            assert abs(errors["max"]) <= res.velocity, (errors, where)
            assert abs(errors["min"]) <= res.velocity, (errors, where)
            assert abs(errors["period"]) <= st.period_resolution, (errors, where)
            assert tr["stick_fraction"] - 2 * res.sample_interval / st.period \
                <= st.stick_fraction <= tr["stick_band"], (st.stick_fraction, tr, where)
            rows.append({"run": run.run, **errors, "dw": res.velocity,
                         "dT": st.period_resolution})
        else:
            assert math.isnan(st.omega_max) and math.isnan(st.period), where
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def nominal_runs() -> list[Run]:
    return record()


# -- against the truth -------------------------------------------------------------------------
def test_default_sensing_agrees_with_the_noiseless_truth(nominal_runs):
    errors = check_against_truth(nominal_runs, Sensing())
    assert len(errors) == 5  # 1.0 and 2.4 V from both starts, 3.8 V from rest
    # Far inside the resolution: the resolution is a worst-case bound.
    assert (errors["max"].abs() < 0.2 * errors["dw"]).all(), errors


@pytest.mark.parametrize("sensing", [
    Sensing(sample_rate_Hz=100.0),
    Sensing(sample_rate_Hz=1000.0),
    Sensing(counts_per_rev_lower=500, counts_per_rev_upper=500),
    Sensing(u_noise_V=0.02),
], ids=["100Hz", "1kHz", "500counts", "noise20mV"])
def test_robust_to_sample_rate_encoder_and_voltage_noise(sensing):
    runs = record(sensing, voltages=(1.0, 3.8, 4.5))
    check_against_truth(runs, sensing)


def test_hidden_effects_memory_against_its_truth_and_thermal_drift_settles():
    # Frictional memory, the shipped data's kind of effect: its state restarts at rest in every
    # run, so the noiseless truth of the same law applies.
    memory = dataclasses.replace(SPEC, effect=Effect("frictional_memory", 0.15))
    check_against_truth(record(voltages=(1.0, 3.8, 4.5), spec=memory), Sensing(), memory)
    # Thermal drift: the oil warms over a run and across runs (how much depends on the runs
    # before), so there is no common truth; the runs still settle.
    drift = dataclasses.replace(SPEC, effect=Effect("thermal_drift", 0.05))
    for run in steady(record(voltages=(1.0, 4.5), spec=drift)):
        st = analyse_run(run)
        assert st.settled, st.settle_reason
        assert st.regime == "stick_slip" or run.u_c > 4, st.settle_reason


def test_the_resolution_follows_the_encoder_and_the_window(nominal_runs):
    st = analyse_run(steady(nominal_runs)[2])
    q, dt = 2 * np.pi / 2000, 0.005
    assert st.resolution.angle_step == pytest.approx(q, rel=1e-4)
    assert st.resolution.velocity == pytest.approx(velocity_resolution(q, 81, dt))
    assert st.resolution.velocity == pytest.approx(3.9 * q / 0.405, rel=0.01)  # ~3.9 q / W
    fine = analyse_run(steady(nominal_runs)[2], ExperimentSettings(velocity_window_s=0.8))
    assert fine.resolution.velocity == pytest.approx(st.resolution.velocity / 2, rel=0.02)


# -- the condition ------------------------------------------------------------------------------
def test_condition_summary_finds_the_boundary_and_the_coexistence(nominal_runs, tmp_path):
    condition = Condition(INFO, tuple(nominal_runs))
    result = analyse_condition(condition)
    table = result.table
    assert list(table.columns) == list(EXPERIMENT_COLUMNS)
    assert len(table) == 2 * len(VOLTAGES) and table["settled"].all()
    for u, (rest, spun) in EXPECTED.items():
        rows = table[table["u_c"] == u].set_index("start")["regime"]
        assert (rows["rest"], rows["spun_up"]) == (rest, spun), u
    summary = result.summary
    nov = summary["no_vibration_above"]
    assert (nov["value"], nov["lower_bound"], nov["upper_bound"]) == (4.5, 3.8, 4.5)
    assert nov["resolution"] == pytest.approx(0.7)
    coex = summary["coexistence"]
    assert coex["value"] == [3.8, 3.8] and coex["voltages"] == [3.8]
    assert coex["lower_edge"] == [2.4, 3.8] and coex["upper_edge"] == [3.8, 4.5]
    assert coex["resolution"] == pytest.approx(1.4)
    assert summary["regime_ranges"]["stuck"] == [0.05, 0.05]
    # The encoder steps pooled over the condition resolve even the run that never moves.
    stuck = table[(table["u_c"] == 0.05) & (table["start"] == "rest")].iloc[0]
    assert stuck["angle_step"] == pytest.approx(2 * np.pi / 2000, rel=1e-4)

    write_outputs(result, tmp_path / "experiment.csv", tmp_path / "summary.json",
                  tmp_path / "timeseries.csv")
    back = read_table(tmp_path / "experiment.csv")
    assert back["settled"].dtype == bool and list(back["regime"]) == list(table["regime"])
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(
        json.dumps(summary))
    assert choose_timeseries(table, summary) == [1.0, 2.4, 3.8, 4.5]
    # The traces of Fig. 13: the analysed part of the last run at each voltage and start.
    traces = read_timeseries(tmp_path / "timeseries.csv")
    assert list(traces.columns) == list(TIMESERIES_COLUMNS)
    for (u, start), shown in traces.groupby(["u_c", "start"], sort=False):
        st = [s for s in result.states if s.u_c == u and s.start == start][-1]
        assert set(shown["run"]) == {st.run}
        assert np.allclose(shown["t"], st.t, rtol=SIX_DIGITS, atol=0)
        assert np.allclose(shown["omega_l"], st.omega_l, rtol=SIX_DIGITS, atol=0)
        assert (shown["rest_l"].to_numpy() == st.rest_l).all()
    assert sorted(set(traces["u_c"])) == [1.0, 2.4, 3.8, 4.5]

    # The figures and the section, from the result files only.
    figures = {name: tmp_path / f"{name}.png" for name in ("diagram", "period", "timeseries")}
    back_summary = json.loads((tmp_path / "summary.json").read_text())
    save_figure(plot_measured_diagram(back, back_summary), figures["diagram"])
    save_figure(plot_periods(back, back_summary), figures["period"])
    save_figure(plot_timeseries(back, traces), figures["timeseries"])
    assert all(p.stat().st_size > 10_000 for p in figures.values())
    section = experiment_section({"exp": {"table": back, "summary": back_summary,
                                          "figures": figures}})
    assert isinstance(section, Section) and section.anchor == "experiment"
    html = "\n".join(section.subsections[0].blocks)
    assert html.count("data:image/png;base64,") == 3
    assert "(3.8, 4.5]" in "\n".join(section.blocks)


def _row(u, start, regime, settled=True, extrapolated=False):
    return {"run": f"{u}-{start}", "u_c": u, "start": start, "regime": regime, "settled": settled,
            "settle_reason": "" if settled else "not settled: too short", "omega_mean": 1.0,
            "omega_max": np.nan, "omega_min": np.nan, "period": np.nan,
            "extrapolated": extrapolated}


def test_summary_brackets_respect_unsettled_runs_and_the_grid_ends():
    rows = [_row(1.0, s, "stick_slip") for s in ("rest", "spun_up")]
    rows += [_row(2.0, "rest", "stick_slip"), _row(2.0, "spun_up", "equilibrium")]
    rows += [_row(3.0, "rest", "equilibrium"), _row(3.0, "spun_up", "", settled=False)]
    rows += [_row(4.0, s, "equilibrium") for s in ("rest", "spun_up")]
    summary = summarise(pd.DataFrame(rows))
    nov = summary["no_vibration_above"]
    assert (nov["lower_bound"], nov["upper_bound"], nov["value"]) == (2.0, 4.0, 4.0)
    coex = summary["coexistence"]
    assert coex["value"] == [2.0, 2.0]
    assert coex["lower_edge"] == [1.0, 2.0] and coex["upper_edge"] == [2.0, 4.0]
    assert [u["run"] for u in summary["unsettled"]] == ["3.0-spun_up"]
    # Nothing extrapolated here; the counts are those of the settled runs behind each result.
    assert (nov["runs"], nov["extrapolated_runs"]) == (4, 0)  # 2.0 V (both), 4.0 V (both)
    assert (coex["runs"], coex["extrapolated_runs"]) == (6, 0)  # 1.0, 2.0 and 4.0 V

    vibrating = summarise(pd.DataFrame([_row(u, "rest", "stick_slip") for u in (1.0, 2.0)]))
    assert vibrating["no_vibration_above"]["value"] is None
    assert "highest u_c measured" in vibrating["no_vibration_above"]["absent_reason"]
    quiet = summarise(pd.DataFrame([_row(u, "rest", "equilibrium") for u in (1.0, 2.0)]))
    assert quiet["no_vibration_above"]["value"] is None
    assert quiet["coexistence"]["value"] is None and quiet["coexistence"]["resolution"] == 1.0


# -- runs that do not settle, and odd logs --------------------------------------------------------
def test_a_run_too_short_to_settle_says_so():
    runs = steady(record(voltages=(4.5,), duration=12.0))
    for run in runs:  # a decaying oscillation, 12 s after the step
        st = analyse_run(run)
        assert not st.settled and st.regime == "", st.settle_reason
        assert st.settle_reason.startswith("not settled") and math.isnan(st.omega_mean)
    short = steady(record(voltages=(4.5,), duration=3.0))[0]
    st = analyse_run(short)
    assert not st.settled and "record too short" in st.settle_reason
    row = experiment_table([st]).iloc[0]
    assert not row["settled"] and row["regime"] == "" and row["settle_reason"]


def test_a_long_stick_phase_is_not_taken_for_stuck():
    # At 0.3 V the stick phases last about 14 s; 20 s from rest hold one stick and one slip.
    run = steady(record(voltages=(0.3,), duration=20.0))[0]
    st = analyse_run(run)
    assert not st.settled, st.settle_reason


def test_noisy_logged_voltage_non_uniform_sampling_and_negative_voltage(nominal_runs):
    run = steady(nominal_runs)[3]  # 1.0 V spun up
    ref = analyse_run(run)
    rng = np.random.default_rng(0)
    noisy = dataclasses.replace(run, u=run.u + 0.01 * rng.standard_normal(run.u.size))
    assert last_change_index(noisy.u) == last_change_index(run.u)
    keep = np.ones(run.t.size, bool)
    keep[7::53] = False  # dropped samples: the analysis resamples onto a uniform grid
    gappy = dataclasses.replace(run, t=run.t[keep], u=run.u[keep], theta_u=run.theta_u[keep],
                                theta_l=run.theta_l[keep])
    mirrored = dataclasses.replace(run, u=-run.u, theta_u=-run.theta_u, theta_l=-run.theta_l,
                                   u_c=-run.u_c)
    dw = ref.resolution.velocity
    for other in (analyse_run(noisy), analyse_run(gappy)):
        assert other.regime == ref.regime == "stick_slip"
        assert other.omega_max == pytest.approx(ref.omega_max, abs=dw)
        assert other.period == pytest.approx(ref.period, abs=2 * ref.period_resolution)
    neg = analyse_run(mirrored)
    assert neg.regime == "stick_slip" and neg.omega_mean == pytest.approx(-ref.omega_mean)
    assert (neg.omega_max, neg.omega_min) == pytest.approx((-ref.omega_min, -ref.omega_max))


def test_continuous_angles_get_an_equivalent_quantiser():
    t = np.arange(0.0, 68.0, 0.005)
    schedule = VoltageSchedule.steps([0.0, 8.0], [6.0, 1.0])
    res = simulate(NOMINAL, schedule, t)
    rng = np.random.default_rng(1)
    run = Run(run="c", file="c.csv", purpose="steady_state", start="spun_up", t=t,
              u=schedule(t), theta_u=res.theta_u + 2e-4 * rng.standard_normal(t.size),
              theta_l=res.theta_l + 2e-4 * rng.standard_normal(t.size), u_c=1.0)
    q, quantised = angle_step(run.theta_l)
    assert not quantised and q == pytest.approx(np.sqrt(12) * 2e-4, rel=0.3)
    st = analyse_run(run)
    assert st.regime == "stick_slip", st.settle_reason
    assert st.omega_max == pytest.approx(5.946, abs=st.resolution.velocity)


# -- building blocks ------------------------------------------------------------------------------
def test_angle_step_and_rest_mask():
    q = 2 * np.pi / 1000
    rng = np.random.default_rng(2)
    theta = q * np.floor(np.cumsum(rng.uniform(0, 3, 500)) + 0.3)
    assert angle_step(np.round(theta, 6)) == (pytest.approx(q, rel=1e-4), True)
    fast = q * np.floor(np.cumsum(rng.uniform(5.0, 9.0, 500)))  # never a single count per sample
    assert angle_step(fast)[0] == pytest.approx(q, rel=1e-4)
    still = np.r_[np.zeros(50), q * (np.arange(50) % 2), q * np.arange(1, 51)]
    mask = rest_mask(still, 11, 1.5 * q)
    assert mask[:100].all() and not mask[-30:].any()  # one-count dither is rest, motion is not


def test_figures_are_figures(nominal_runs):
    states = tuple(analyse_run(r) for r in steady(nominal_runs)[4:8])
    table = experiment_table(states)
    summary = summarise(table)
    traces = timeseries_table(ConditionExperiment("exp", states, table, summary), [2.4, 3.8])
    for fig in (plot_measured_diagram(table, summary), plot_periods(table, summary),
                plot_timeseries(table, traces)):
        assert isinstance(fig, Figure)
    assert len(plot_timeseries(table, traces).axes) == 4
    # A voltage without runs is a row of the figure that says so.
    none = timeseries_table(ConditionExperiment("exp", states, table, summary), [9.0])
    assert list(none["run"]) == ["", ""]
    fig = plot_timeseries(table, none)
    assert [t.get_text() for ax in fig.axes for t in ax.texts] == ["no run", "no run"]


def test_settings_are_checked():
    with pytest.raises(ValueError, match="min_cycles"):
        ExperimentSettings(min_cycles=0)
    with pytest.raises(ValueError, match="velocity_window_s"):
        ExperimentSettings(velocity_window_s=-1.0)
    assert ExperimentSettings.from_mapping({"min_cycles": 3, "timeseries_u_c": []}).min_cycles == 3


# -- short records: decaying and converging oscillations ----------------------------------------
def _truncated(run: Run, seconds: float) -> Run:
    """The run as if its log had stopped ``seconds`` after the last change of u."""
    t_step = 0.0 if run.start == "rest" else protocol().spin_up_s
    keep = run.t <= t_step + seconds + 1e-9
    return dataclasses.replace(run, t=run.t[keep], u=run.u[keep], theta_u=run.theta_u[keep],
                               theta_l=run.theta_l[keep])


def test_a_decaying_transient_above_C_is_an_extrapolated_equilibrium_at_the_linear_rate(
        nominal_runs):
    # 4.5 V lies above the fold E (3.83 V for Table 1): the isolated equilibrium is the only
    # steady state, and 30 s after the step the oscillation still decays (peak to peak ~0.4
    # rad/s, above the resolution): the record holds no constant velocity.
    for run in [r for r in steady(nominal_runs) if r.u_c == 4.5]:
        st = analyse_run(_truncated(run, 30.0))
        assert st.settled and st.regime == "equilibrium" and st.extrapolated, st.settle_reason
        assert "extrapolated" in st.settle_reason and "decays at" in st.settle_reason
        row = st.row()
        # The truth, independently: the model's equilibrium at the commanded (DAC) voltage and
        # the decay rate of its linearisation there (eq. 1; the slow complex pair).
        omega_eq = float(equilibrium_branch(NOMINAL, [float(run.u[-1])])["omega_eq"].iloc[0])
        rate = -float(np.max(np.linalg.eigvals(jacobian(NOMINAL, omega_eq)).real))
        assert abs(row["decay_rate"] - rate) <= 3.0 * row["decay_rate_se"], (row, rate)
        assert abs(row["omega_mean"] - omega_eq) <= 3.0 * row["omega_mean_se"], (row, omega_eq)
        assert row["omega_mean_se"] < st.resolution.velocity  # precise, and says how precise
        assert math.isnan(row["omega_max"]) and row["n_cycles"] == 0


def test_a_decaying_transient_is_never_a_cycle(nominal_runs):
    # Near the end of the decay, two cycles may agree within the resolution (the change per
    # cycle falls below it): the envelope over all extrema since the step still decays, so
    # whatever the record length, the run is an equilibrium, never a cycle.
    runs = [r for r in steady(nominal_runs) if r.u_c == 4.5]
    for run in runs:
        for seconds in (28.0, 34.0, 38.0, 40.0, 46.0, 48.0, 54.0):
            st = analyse_run(_truncated(run, seconds))
            where = f"{run.start}, {seconds} s: {st.settle_reason}"
            assert st.regime == "equilibrium", where
            omega_eq = float(equilibrium_branch(NOMINAL, [float(run.u[-1])])["omega_eq"].iloc[0])
            bound = 3.0 * st.row()["omega_mean_se"] if st.extrapolated else st.resolution.velocity
            assert abs(st.omega_mean - omega_eq) <= bound, where


def _synthetic(omega, duration=30.0, rate_Hz=200.0, counts=2000) -> Run:
    """A steady-state run whose lower-disc velocity is ``omega(t)`` [rad/s], read by an encoder
    of ``counts`` per revolution at ``rate_Hz``."""
    fine = np.arange(0.0, duration + 1e-9, 1e-4)
    w = omega(fine)
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * 1e-4)])
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate_Hz)
    q = 2 * np.pi / counts
    reading = q * np.floor(np.interp(t, fine, theta) / q + 0.37)
    return Run(run="synthetic", file="synthetic.csv", purpose="steady_state", start="rest", t=t,
               u=np.full(t.size, 2.0), theta_u=reading.copy(), theta_l=reading, u_c=2.0)


OMEGA_T = 1.37  # [rad/s] the set-up's torsional frequency (period 4.6 s)


def test_a_converging_cycle_is_recognised_with_its_limit():
    # Amplitude (half peak to peak) 0.5 + 2 exp(-0.06 t) rad/s about 5 rad/s: after 30 s it is
    # still 0.17 rad/s above its limit and changes by ~0.04 rad/s per cycle (beyond 2 dw).
    level, limit, a, rate = 5.0, 0.5, 2.0, 0.06
    st = analyse_run(_synthetic(
        lambda t: level + (limit + a * np.exp(-rate * t)) * np.cos(OMEGA_T * t)))
    assert st.settled and st.regime == "cycle" and st.extrapolated, st.settle_reason
    row = st.row()
    assert abs(row["decay_rate"] - rate) <= 3.0 * row["decay_rate_se"], row
    assert st.decay is not None and abs(st.decay.limit - limit) <= 3.0 * st.decay.limit_se
    dw = st.resolution.velocity
    assert abs(st.omega_max - (level + limit)) <= 3.0 * st.decay.limit_se + dw
    assert abs(st.omega_min - (level - limit)) <= 3.0 * st.decay.limit_se + dw
    assert st.period == pytest.approx(2 * np.pi / OMEGA_T, rel=0.01)


def test_runs_whose_limit_cannot_be_decided_stay_not_settled():
    # A growing oscillation: no limit within the record.
    st = analyse_run(_synthetic(lambda t: 5.0 + 0.05 * np.exp(0.05 * t) * np.cos(OMEGA_T * t)))
    assert not st.settled and st.regime == "" and "still grows" in st.settle_reason
    # An oscillation of 1 rad/s whose amplitude jitters by 30 % from half-cycle to half-cycle
    # without a trend (irregular: no limit cycle; too large for noise on 2 rad/s): its decay rate
    # is not measurable, whatever the draw.
    for seed in range(3):
        jitter = 1.0 + 0.3 * np.random.default_rng(seed).standard_normal(40)
        run = _synthetic(lambda t, j=jitter: 2.0 + np.interp(
            t, np.arange(j.size) * np.pi / OMEGA_T, j) * np.cos(OMEGA_T * t))
        st = analyse_run(run)
        assert not st.settled and not st.extrapolated, st.settle_reason
        assert "no measurable decay" in st.settle_reason, st.settle_reason
        assert math.isnan(st.omega_mean) and np.isfinite(st.row()["decay_rate_se"])


def test_summary_counts_the_extrapolated_runs_behind_its_brackets():
    rows = [_row(1.0, s, "stick_slip") for s in ("rest", "spun_up")]
    rows += [_row(2.0, "rest", "stick_slip"),
             _row(2.0, "spun_up", "equilibrium", extrapolated=True)]
    rows += [_row(3.0, s, "equilibrium", extrapolated=True) for s in ("rest", "spun_up")]
    rows += [_row(4.0, s, "equilibrium") for s in ("rest", "spun_up")]
    summary = summarise(pd.DataFrame(rows))
    nov = summary["no_vibration_above"]
    assert (nov["lower_bound"], nov["upper_bound"]) == (2.0, 3.0)  # the extrapolated runs count
    assert (nov["runs"], nov["extrapolated_runs"]) == (6, 3)
    coex = summary["coexistence"]
    assert coex["value"] == [2.0, 2.0] and coex["upper_edge"] == [2.0, 3.0]
    assert (coex["runs"], coex["extrapolated_runs"]) == (6, 3)
    assert summary["extrapolated_runs"] == 3
    # ... and the report says so.
    assert "3 of 6 runs behind it extrapolated" in report_experiment._boundary_text(nov)


def test_one_stick_slip_cycle_that_ends_in_its_starting_state_is_the_limit_cycle(nominal_runs):
    # At 1.0 V the period is 6.65 s: 12 s from rest hold one complete cycle after the initial
    # stick; spun up, 15 s hold one complete cycle, which starts after the short stick of the
    # spin-down and so does not end in its starting state; 19 s hold one after a full stick.
    runs = {r.start: r for r in steady(nominal_runs) if r.u_c == 1.0}
    q = 2 * np.pi / Sensing().counts_per_rev_lower
    for start, seconds in (("rest", 12.0), ("spun_up", 19.0)):
        st = analyse_run(_truncated(runs[start], seconds))
        assert st.regime == "stick_slip" and st.n_cycles == 1, st.settle_reason
        assert "ends in the state it starts from" in st.settle_reason
        tr = truth(1.0, start, Sensing(), q)
        assert abs(st.omega_max - tr["omega_max"]) <= st.resolution.velocity, (st, tr)
        assert abs(st.period - tr["period"]) <= st.period_resolution, (st.period, tr)
        assert math.isnan(st.period_std)  # one cycle: no spread to report
    st = analyse_run(_truncated(runs["spun_up"], 15.0))
    assert not st.settled and "does not end in the state it starts from" in st.settle_reason
