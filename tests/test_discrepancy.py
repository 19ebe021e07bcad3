"""[discrepancy]: an effect hidden in virtual-set-up data must be named; none must give "none";
an effect outside the candidates must not get a wrong name.

Each dataset is small (20 runs) and made with one effect at a strength drawn from a range that
changes the diagram noticeably, and a random seed. The draws come from one generator seeded by
``STICKSLIP_TEST_SEED`` (default 2026, so CI is reproducible; set it to another integer to draw
new data); the seed and strength are in every failure message.
"""

from __future__ import annotations

import functools
import math
import os
import zlib

import numpy as np
import pytest

from stickslip import discrepancy as D
from stickslip import experiment as X
from stickslip import rig
from stickslip.logs import Condition, ConditionInfo
from stickslip.model import NOMINAL

SESSION_SEED = int(os.environ.get("STICKSLIP_TEST_SEED", "2026"))

#: Strength ranges that matter (they move E or the amplitudes by more than the experiment's
#: resolution), in the units of stickslip.rig.EFFECTS.
RANGES = {
    "position_friction": (0.05, 0.15),
    "frictional_memory": (0.08, 0.3),
    "dwell_stiction": (0.15, 0.4),
    "thermal_drift": (0.015, 0.04),
    "string_damping": (0.002, 0.008),
    "motor_lag": (0.05, 0.2),
}

#: 20 runs: the tests are over runs (held-out runs are the units), so fewer but longer runs
#: would cost power for the same data.
SMALL = rig.Protocol(staircase_levels=(0.5, 1.0, 1.5, 2.0, 3.0), staircase_dwell_s=10.0,
                     constant_u=(0.8, 2.0), constant_duration_s=30.0,
                     steady_u_c=(0.4, 0.9, 1.4, 1.9, 2.4, 2.9, 3.5, 4.3),
                     steady_duration_s=30.0, spin_up_s=5.0)
INFO = ConditionInfo(id="T", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                     lubricant="ondina oil 68", known={"k_m": NOMINAL.k_m}, notes="")


def draw(effect: str) -> tuple[float, int]:
    rng = np.random.default_rng([SESSION_SEED, zlib.crc32(effect.encode())])
    lo, hi = RANGES.get(effect, (0.0, 0.0))
    return float(rng.uniform(lo, hi)), int(rng.integers(0, 2**31))


@functools.cache
def condition_with(effect: str, strength: float, seed: int) -> Condition:
    spec = rig.ConditionSpec(INFO, NOMINAL, rig.Effect(effect, strength))
    runs = rig.record_condition(spec, rig.Sensing(), SMALL, seed)
    return Condition(INFO, tuple(r.run for r in runs))


@functools.cache
def verdict_of(effect: str) -> tuple[list[str], D.Diagnosis, str]:
    strength, seed = draw(effect)
    obs = D.observations(condition_with(effect, strength, seed), NOMINAL.k_m)
    # The shape start is deliberately off: the diagnosis must not need the truth.
    d = D.diagnose(obs, {"omega_sl": 1.0, "delta_sl": 1.5})
    where = (f"{effect} strength {strength:.4g}, rig seed {seed} "
             f"(STICKSLIP_TEST_SEED={SESSION_SEED})")
    return d.verdict, d, where


@pytest.mark.parametrize("effect", [e for e in D.CANDIDATES])
def test_hidden_effect_is_named(effect):
    verdict, d, where = verdict_of(effect)
    tests = [(t.candidate, t.base, round(t.gain, 4), t.p_value) for t in d.tests]
    assert verdict == [effect], f"{where}: verdict {verdict}; tests {tests}"


def test_no_effect_gives_none():
    verdict, d, where = verdict_of("none")
    assert verdict == ["none"], f"{where}: verdict {verdict}"


def test_effect_outside_the_candidates_gets_no_wrong_name():
    verdict, d, where = verdict_of("motor_lag")
    assert not set(verdict) & set(D.CANDIDATES), f"{where}: verdict {verdict}"
    assert verdict in (["none"], ["unexplained"])


@pytest.mark.parametrize("effect, key, truth", [
    ("frictional_memory", "memory_tau", lambda s: s),
    ("position_friction", "ripple", lambda s: s),
    ("string_damping", "c_theta", lambda s: s),
    ("dwell_stiction", "dwell_gain", lambda s: s * NOMINAL.T_sl),
])
def test_fitted_extension_recovers_the_truth(effect, key, truth):
    """The named cause's parameter matches the rig's within 4 standard errors or 10 %."""
    _, d, where = verdict_of(effect)
    strength, _ = draw(effect)
    p = D.extension_parameters(d.extended)[effect]
    err = abs(p[key] - truth(strength))
    assert err < max(4 * p[key + "_se"], 0.1 * truth(strength)), (where, p)


def test_gain_is_measured_on_the_diagram():
    """With memory hidden, the extended model reproduces the simulated experiment better than
    the nominal one, and the documents say so."""
    cond = condition_with("frictional_memory", *draw("frictional_memory"))
    measured = X.analyse_condition(cond)
    result = D.analyse(cond, NOMINAL, measured.table, measured.summary, None,
                       D.DiscrepancySettings(sweep_step=0.25))
    doc = result.document
    assert doc["verdict"] == ["frictional_memory"]
    before, after = doc["diagram_errors"]["before"], doc["diagram_errors"]["after"]
    assert after["rms_omega_max"] < 0.5 * before["rms_omega_max"]
    assert after["regime_agreement"] >= before["regime_agreement"] - 0.1
    held = doc["held_out_prediction"]
    assert held["extended"]["rms_omega_max"] < held["nominal"]["rms_omega_max"]
    table = result.extended_table
    assert set(table.branch) == {"sweep_up", "sweep_down"}
    assert (table.kind == "stick_slip").any() and (table.kind == "equilibrium").any()
    assert doc["extended_diagram"]["E"]["u_c"] is not None
    assert "frictional memory" in doc["summary"]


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
