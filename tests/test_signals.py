"""The signal concepts every stage reads from the logs (stickslip.signals): against their
definitions and analytic signals."""

import math

import numpy as np
import pytest

from stickslip.signals import (
    angle_step,
    counts,
    encoder_quantum,
    increments,
    intervals,
    quantise,
    rest_mask,
    velocity,
    velocity_resolution,
    window_samples,
)

Q = 2 * np.pi / 2000


# -- the encoder quantum -------------------------------------------------------------------------
@pytest.mark.parametrize("options", [{}, {"tolerance": 0.02, "refine": None}],
                         ids=["experiment", "identification"])
def test_quantum_is_found_when_no_single_count_step_occurs(options):
    rng = np.random.default_rng(0)
    steps = np.cumsum(rng.integers(2, 6, 500))  # never a one-count increment
    moves = increments(steps * Q + 0.3)
    assert moves.min() == pytest.approx(2 * Q)
    assert encoder_quantum(moves, **options) == pytest.approx(Q, rel=1e-9)


def test_quantum_of_runs_pooled_and_of_a_reading_with_few_digits():
    rng = np.random.default_rng(1)
    runs = [Q * np.floor(np.cumsum(rng.uniform(0.0, 3.0, 300)) + 0.4) for _ in range(3)]
    assert angle_step(runs) == (pytest.approx(Q, rel=1e-6), True)
    # Written with 5 decimals: off a whole multiple by up to 5e-6 rad, 0.003 steps.
    assert angle_step(np.round(runs[0], 5)) == (pytest.approx(Q, rel=1e-4), True)
    # ... which the loader's strict tolerance (all increments within 5e-4 steps) refuses.
    assert encoder_quantum(increments(np.round(runs[0], 5)), tolerance=5e-4, share=1.0,
                           max_divisor=1, refine=math.inf) is None


def test_a_continuous_reading_gets_the_quantiser_of_its_noise():
    rng = np.random.default_rng(2)
    theta = 0.5 * np.sin(np.linspace(0.0, 10.0, 5000)) + 1e-4 * rng.standard_normal(5000)
    assert encoder_quantum(increments(theta)) is None
    q, quantised = angle_step(theta)
    assert not quantised and q == pytest.approx(math.sqrt(12) * 1e-4, rel=0.1)
    # Fewer moves than can be checked: the smallest bounds the step.
    assert angle_step(np.r_[np.zeros(20), Q, Q, 2 * Q]) == (pytest.approx(Q), True)


# -- quantisation ----------------------------------------------------------------------------------
def test_quantise_as_an_encoder_and_as_a_dac():
    x = np.linspace(-3.0, 3.0, 1001)
    enc = quantise(x, Q, phase=0.3)
    assert np.all((x - enc >= -0.3 * Q - 1e-12) & (x - enc < 0.7 * Q + 1e-12))
    assert np.allclose(counts(enc, Q), np.round((enc - enc[0]) / Q), atol=0)
    assert np.allclose(counts(enc, Q) % 1.0, 0.0)
    dac = quantise(x, 0.01)
    assert np.max(np.abs(dac - x)) <= 0.005 + 1e-12
    assert np.allclose(dac / 0.01, np.round(dac / 0.01), atol=1e-9)


# -- stretches and rest ----------------------------------------------------------------------------
def test_intervals_are_the_stretches_of_true():
    rng = np.random.default_rng(3)
    for _ in range(50):
        mask = rng.random(int(rng.integers(0, 40))) < 0.5
        rebuilt = np.zeros(mask.size, bool)
        for i0, i1 in intervals(mask):
            assert 0 <= i0 < i1 <= mask.size and mask[i0:i1].all()
            assert (i0 == 0 or not mask[i0 - 1]) and (i1 == mask.size or not mask[i1])
            rebuilt[i0:i1] = True
        assert (rebuilt == mask).all()


def _rest_by_definition(x, m, span, partial):
    """Covered by a window of m samples (cut short at the ends when ``partial``) whose range
    is <= span."""
    n = x.size
    starts = range(-(m // 2), n - m // 2) if partial else range(0, n - m + 1)
    out = np.zeros(n, bool)
    for a in starts:
        lo, hi = max(a, 0), min(a + m, n)
        if np.ptp(x[lo:hi]) <= span:
            out[lo:hi] = True
    return out


@pytest.mark.parametrize("m", [3, 4, 10, 11])
@pytest.mark.parametrize("partial", [True, False])
def test_rest_mask_is_its_definition(m, partial):
    rng = np.random.default_rng(m)
    for _ in range(30):
        x = np.cumsum(rng.choice([0, 0, 0, 1, 2], int(rng.integers(m, 80))) * (rng.random() < 0.9))
        assert (rest_mask(x, m, 1.0, partial_windows=partial)
                == _rest_by_definition(x, m, 1.0, partial)).all()


def test_rest_mask_dither_and_the_ends_of_a_record():
    still = np.r_[np.zeros(50), Q * (np.arange(50) % 2), Q * np.arange(1, 51)]
    mask = rest_mask(still, 11, 1.5 * Q)
    assert mask[:100].all() and not mask[-30:].any()  # one-count dither is rest, motion is not
    # A stick of 8 samples at the end: rest only when windows cut short by the end count.
    end = np.r_[Q * np.arange(40), np.full(8, 40 * Q)]
    assert rest_mask(end, 11, 1.5 * Q)[-8:].all()
    assert not rest_mask(end, 11, 1.5 * Q, partial_windows=False).any()
    assert not rest_mask(np.zeros(5), 11, 1.0, partial_windows=False).any()


# -- velocity --------------------------------------------------------------------------------------
def test_velocity_of_an_analytic_signal():
    dt, omega_0 = 0.005, 2 * np.pi / 4.6  # the set-up's torsional frequency
    t = np.arange(0.0, 20.0, dt)
    theta = 3.0 * t + 0.5 * np.sin(omega_0 * t)
    w = window_samples(0.4, dt)
    assert w == 81
    est = velocity(theta, dt, w)
    exact = 3.0 + 0.5 * omega_0 * np.cos(omega_0 * t)
    inner = slice(w, -w)
    # The cubic fit's bias is of order (omega_0 W)^4 / 1000 of the oscillating part.
    assert np.max(np.abs(est[inner] - exact[inner])) < 1e-4 * 0.5 * omega_0
    # Quantised by an encoder: within the velocity resolution.
    read = quantise(theta, Q, phase=0.5)
    dw = velocity_resolution(Q, w, dt)
    assert dw == pytest.approx(3.9 * Q / (w * dt), rel=0.02)
    assert np.max(np.abs(velocity(read, dt, w)[inner] - exact[inner])) <= dw


def test_velocity_is_zero_at_rest_and_never_fitted_across_a_stick():
    dt = 0.005
    t = np.arange(0.0, 4.0, dt)
    theta = np.where(t < 2.0, 0.0, 2.0 * (t - 2.0))  # at rest, then 2 rad/s
    rest = t < 2.0
    est = velocity(theta, dt, 41, rest)
    assert (est[rest] == 0.0).all()
    assert est[~rest] == pytest.approx(2.0, abs=1e-9)
    # Short stretches: finite differences; a lone moving sample, its neighbours' slope or 0.
    short = np.r_[np.zeros(5), 1.0, np.ones(5) * 2.0]
    lone = np.ones(short.size, bool)
    lone[5] = False
    assert velocity(short, 0.1, 5, lone)[5] == pytest.approx(10.0)
    assert velocity(short, 0.1, 5, lone, lone="zero")[5] == 0.0
    two = np.ones(short.size, bool)
    two[4:6] = False
    times = np.r_[np.arange(5) * 0.1, 0.5, np.arange(6, 11) * 0.1 + 0.2]
    assert velocity(short, 0.1, 5, two)[4:6] == pytest.approx([10.0, 10.0])
    assert velocity(short, 0.1, 5, two, times=times)[4:6] == pytest.approx([10.0, 10.0])
    two[6] = False
    uneven = velocity(short, 0.1, 5, two, times=times)[4:7]
    assert uneven[2] == pytest.approx(1.0 / 0.3)
