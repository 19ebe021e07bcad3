"""The event-driven simulator against closed forms, invariants and its own tolerance."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.linalg import expm
from scipy.optimize import brentq

from stickslip.model import (
    NOMINAL,
    AsymmetricCoulombViscous,
    ExtendedStribeck,
    StribeckViscous,
    stribeck_decay,
)
from stickslip.simulate import (
    KernelModel,
    PoincareSection,
    State,
    VoltageSchedule,
    driver,
    flow,
    friction,
    integrate,
    jit,
    layout,
    simulate,
    stable_max_step,
)

RTOL = 1e-9


def _linear_solution(A, B, x0, schedule, t):
    """x' = A x + B u(t) with piecewise-constant u, exactly, by the augmented matrix exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = B
    out = np.empty((t.size, n))
    x, t_prev = np.asarray(x0, float), t[0]
    times = list(schedule.times[1:]) + [np.inf]
    k = 0
    for i, ti in enumerate(t):
        while times[k] <= ti:  # propagate to the voltage step, then switch u
            x = (expm(M * (times[k] - t_prev)) @ np.append(x, schedule.values[k]))[:n]
            t_prev = times[k]
            k += 1
        out[i] = (expm(M * (ti - t_prev)) @ np.append(x, schedule.values[k]))[:n]
        x, t_prev = out[i], ti
    return out


def test_viscous_only_is_linear_and_matches_matrix_exponential():
    # No dry friction and symmetric viscous friction: (1) is linear in [alpha, w_u, w_l, theta_u].
    p = NOMINAL.replace(T_su=0.0, dT_su=0.0, db_u=0.0, T_sl=0.0, T_cl=0.0, b_l=0.05, c_theta=0.01)
    J_u, J_A, k, c, b_u, b_l = p.J_u, p.J_A, p.k_theta, p.c_theta, p.b_u, p.b_l
    A = np.array([
        [0.0, -1.0, 1.0, 0.0],
        [k / J_u, -(b_u + c) / J_u, c / J_u, 0.0],
        [-k / J_A, c / J_A, -(b_l + c) / J_A, 0.0],
        [0.0, 1.0, 0.0, 0.0],
    ])
    B = np.array([0.0, p.k_m / J_u, 0.0, 0.0])
    # Velocities change sign (the voltage reverses), so the mode logic is exercised too.
    schedule = VoltageSchedule.steps([0.0, 7.0, 15.0], [1.5, -2.0, 0.3])
    x0 = State(alpha=0.5, omega_u=-1.0, omega_l=2.0, theta_u=0.1)
    t = np.linspace(0.0, 30.0, 301)
    res = simulate(p, schedule, t, initial=x0, rtol=RTOL, atol=1e-12)
    assert res.success
    exact = _linear_solution(A, B, [0.5, -1.0, 2.0, 0.1], schedule, t)
    got = np.column_stack([res.alpha, res.omega_u, res.omega_l, res.theta_u])
    assert_allclose(got, exact, rtol=0, atol=1e-7 * np.abs(exact).max())
    assert set(res.mode_l) == {-1, 1} and not (res.mode_l == 0).any()


def test_lower_stick_phase_is_linear_and_break_away_time_is_exact():
    # From rest at u_c = 1 V the lower disc sticks while the upper disc winds the string:
    # J_u w_u' = k_m u_c - k_theta theta_u - T_cu(0+) - (b_u + db_u) w_u, theta_l = 0.
    p = NOMINAL
    u_c = 1.0
    A = np.array([[0.0, 1.0], [-p.k_theta / p.J_u, -(p.b_u + p.db_u) / p.J_u]])
    B = np.array([0.0, (p.k_m * u_c - (p.T_su + p.dT_su)) / p.J_u])
    one = VoltageSchedule.constant(1.0)

    def closed_form(t):
        return _linear_solution(A, B, [0.0, 0.0], one, np.atleast_1d(t))

    # Break-away: the string torque k_theta |alpha| = k_theta theta_u reaches T_sl (eq. 2).
    t_break = brentq(lambda t: p.k_theta * closed_form([0.0, t])[-1, 0] - p.T_sl, 0.1, 20.0,
                     xtol=1e-14)
    t = np.linspace(0.0, t_break * 0.999, 200)
    res = simulate(p, u_c, np.append(t, t_break + 1.0), rtol=RTOL, atol=1e-12)
    exact = closed_form(t)
    assert_allclose(res.theta_u[:-1], exact[:, 0], rtol=1e-8, atol=1e-10)
    assert_allclose(res.omega_u[:-1], exact[:, 1], rtol=1e-8, atol=1e-10)
    assert (res.omega_l[:-1] == 0.0).all() and (res.mode_l[:-1] == 0).all()
    first = res.switches.iloc[0]
    assert (first.disc, first.from_mode, first.to_mode) == ("lower", 0, 1)
    assert first.t == pytest.approx(t_break, rel=1e-9)


def _energy_residual(res):
    stored = res.stored_energy - res.stored_energy[0]
    return (res.work_motor - res.work_dissipated - stored)[-1] / res.work_motor[-1]


def test_energy_balance_over_a_stick_slip_run():
    t = np.linspace(0.0, 200.0, 20001)
    res = simulate(NOMINAL, 1.0, t, rtol=RTOL)
    assert res.success
    assert (res.switches.disc == "lower").sum() > 40  # it is a stick-slip limit cycle
    assert abs(_energy_residual(res)) < 1e-6
    # The motor's work, independently by quadrature of k_m u omega_u over the samples.
    w_motor = np.trapezoid(NOMINAL.k_m * res.u * res.omega_u, t)
    assert w_motor == pytest.approx(res.work_motor[-1], rel=1e-5)


def test_energy_balance_with_reversals_and_string_damping():
    p = NOMINAL.replace(c_theta=0.02)
    schedule = VoltageSchedule.steps([0.0, 40.0, 80.0], [1.2, -1.0, 0.05])
    res = simulate(p, schedule, np.linspace(0.0, 120.0, 1201), rtol=RTOL)
    assert res.success
    # Every mode of both discs occurs: slip both ways and stick.
    assert set(res.mode_u) == {-1, 0, 1} and set(res.mode_l) == {-1, 0, 1}
    assert abs(_energy_residual(res)) < 1e-6


@settings(max_examples=15, deadline=None)
@given(u_c=st.floats(0.05, 6.0), omega0=st.floats(-3.0, 8.0))
def test_energy_balance_property(u_c, omega0):
    res = simulate(NOMINAL, u_c, np.linspace(0.0, 60.0, 61),
                   initial=State(alpha=-0.5, omega_u=omega0, omega_l=omega0), rtol=RTOL)
    assert res.success
    if abs(res.work_motor[-1]) > 1e-3:
        assert abs(_energy_residual(res)) < 1e-6


def _equilibrium_set(p, u_c):
    """alpha_min, alpha_max of eq. (9)."""
    alpha_min = max((-p.k_m * u_c - (p.T_su - p.dT_su)) / p.k_theta, -p.T_sl / p.k_theta)
    alpha_max = min((-p.k_m * u_c + (p.T_su + p.dT_su)) / p.k_theta, p.T_sl / p.k_theta)
    return alpha_min, alpha_max


def test_upper_disc_sticks_when_the_voltage_drops_and_rests_in_the_equilibrium_set():
    # Dry friction stops the upper disc in finite time once the motor torque is gone; both discs
    # then rest with alpha in the equilibrium set of eqs. (8)-(9) for u_c = 0.
    schedule = VoltageSchedule.steps([0.0, 20.0], [1.0, 0.0])
    res = simulate(NOMINAL, schedule, np.linspace(0.0, 60.0, 601), rtol=RTOL)
    fs = res.final_state
    assert (fs.mode_u, fs.mode_l, fs.omega_u, fs.omega_l) == (0, 0, 0.0, 0.0)
    alpha_min, alpha_max = _equilibrium_set(NOMINAL, 0.0)
    assert alpha_min <= fs.alpha <= alpha_max
    upper = res.switches[res.switches.disc == "upper"]
    assert (upper.from_mode.iloc[-1], upper.to_mode.iloc[-1]) == (1, 0)
    assert upper.t.iloc[-1] > 20.0


def test_creeping_approach_to_the_equilibrium_set_below_u_E():
    # Below u_E the overdamped upper disc creeps towards the boundary alpha_max of the
    # equilibrium set (no finite-time stop: the viscous term dominates near rest).
    u_c = 0.12
    res = simulate(NOMINAL, u_c, np.linspace(0.0, 600.0, 121), rtol=RTOL)  # 19 time constants
    alpha_min, alpha_max = _equilibrium_set(NOMINAL, u_c)
    assert res.final_state.mode_l == 0 and (res.mode_l == 0).all()
    assert res.final_state.alpha == pytest.approx(alpha_max, abs=1e-6)
    assert alpha_min <= res.final_state.alpha


def _steady_state_figures(rtol):
    t = np.arange(0.0, 200.0, 1e-3)
    res = simulate(NOMINAL, 1.0, t, rtol=rtol, atol=rtol * 1e-3)
    sw = res.switches[(res.switches.disc == "lower") & (res.switches.from_mode == 0)]
    periods = np.diff(sw.t.to_numpy())[-5:]
    late = t > 150.0
    return periods, res.omega_l[late].max(), res.omega_u[late].max(), res.omega_u[late].min()


def test_halving_the_tolerances_changes_extrema_and_periods_by_less_than_1e_6():
    coarse = _steady_state_figures(RTOL)
    fine = _steady_state_figures(RTOL / 2)
    for a, b in zip(coarse, fine, strict=True):
        assert_allclose(a, b, rtol=1e-6)


def test_kernel_agrees_with_the_solve_ivp_reference():
    t = np.linspace(0.0, 60.0, 601)
    schedule = VoltageSchedule.steps([0.0, 30.0], [1.0, 2.5])
    fast = simulate(NOMINAL, schedule, t, rtol=RTOL)
    ref = simulate(NOMINAL, schedule, t, rtol=RTOL, method="solve_ivp")
    assert len(fast.switches) == len(ref.switches) > 5
    assert_allclose(fast.switches.t, ref.switches.t, rtol=1e-8)
    assert_allclose(fast.omega_l, ref.omega_l, atol=1e-6)
    assert (fast.mode_l == ref.mode_l).all()


def test_cost_is_bounded():
    # The benchmark case: 200 s at 1 V, rtol 1e-9 (bound the work, not the time).
    res = simulate(NOMINAL, 1.0, np.array([0.0, 200.0]), rtol=RTOL)
    assert res.n_rhs < 40_000 and res.n_steps < 3_000


def test_modes_at_samples_agree_with_the_switch_list():
    t = np.linspace(0.0, 40.0, 4001)
    res = simulate(NOMINAL, 1.0, t)
    sw = res.switches[res.switches.disc == "lower"]
    expected = np.zeros(t.size, dtype=int)
    for t_s, to in zip(sw.t, sw.to_mode, strict=True):
        expected[t > t_s] = to
    assert (res.mode_l == expected).all()
    assert (res.omega_l[res.mode_l == 0] == 0.0).all()


def test_sample_times_are_respected_and_dense():
    t = np.sort(np.random.default_rng(1).uniform(0.0, 20.0, 500))
    res = simulate(NOMINAL, 1.0, t, t0=0.0)
    dense = simulate(NOMINAL, 1.0, np.concatenate([[0.0], t]))
    assert_allclose(res.omega_l, dense.omega_l[1:], atol=1e-9)
    assert np.isfinite(res.omega_l).all()


def test_inconsistent_initial_mode_is_rejected():
    with pytest.raises(ValueError, match="upper disc cannot be in mode 0"):
        simulate(NOMINAL, 1.0, [0.0, 1.0], initial=State(mode_u=0))


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="sorted"):
        simulate(NOMINAL, 1.0, [1.0, 0.0])
    with pytest.raises(ValueError, match="strictly"):
        VoltageSchedule.steps([0.0, 0.0], [1.0, 2.0])


# -- friction laws with internal states (ExtendedStribeck) ------------------------------------
def _lower_breakaways(res):
    sw = res.switches
    return sw[(sw.disc == "lower") & (sw.from_mode == 0)].t.to_numpy()


def test_extended_law_with_effects_off_is_the_paper_law():
    t = np.linspace(0.0, 60.0, 601)
    plain = simulate(NOMINAL, 1.0, t)
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction)
    extended = simulate(NOMINAL, 1.0, t, lower=law)
    assert_allclose(_lower_breakaways(extended), _lower_breakaways(plain), rtol=1e-9)
    assert_allclose(extended.omega_l, plain.omega_l, atol=1e-7)
    assert extended.z.shape == (t.size, 4) and (extended.z[:, [0, 1, 3]] == 0.0).all()


@pytest.mark.parametrize("effect", [
    {"ripple": 0.15, "ripple_phase": 0.3},
    {"memory_tau": 0.2},
    {"memory_slip": 0.2},
    {"dwell_gain": 0.05, "dwell_tau": 2.0},
    {"thermal_beta": 0.05, "thermal_C": 20.0, "thermal_h": 0.02},
])
def test_each_effect_changes_the_cycle_and_keeps_the_energy_balance(effect):
    t = np.linspace(0.0, 80.0, 801)
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, **effect)
    res = simulate(NOMINAL, 1.0, t, lower=law, rtol=RTOL)
    assert res.success
    assert abs(_energy_residual(res)) < 1e-6
    plain = _lower_breakaways(simulate(NOMINAL, 1.0, t))
    got = _lower_breakaways(res)
    n = min(plain.size, got.size)
    assert n > 5 and np.abs(got[:n] - plain[:n]).max() > 1e-3


def test_a_lugre_type_memory_breaks_away_at_the_static_level_and_forgets_over_a_slip():
    """``m_s`` is 0 at every break-away (the bristles saturated at the static level), frozen
    while stuck (it lands far below 0: the memory of the fast slip), and in steady slip it is
    the Stribeck factor's ``S(omega) - 1``."""
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, memory_slip=0.2)
    t = np.linspace(0.0, 40.0, 40001)
    res = simulate(NOMINAL, 1.0, t, lower=law)
    m_s, stuck = res.z[:, 3], res.omega_l == 0.0
    breakaways = _lower_breakaways(res)
    assert breakaways.size > 3
    for t_b in breakaways[1:]:
        k = np.searchsorted(res.t, t_b)  # the first sample after it
        assert abs(m_s[k]) < 1e-3 and stuck[k - 1] and m_s[k - 1] < -0.2
        j = k - 1
        while stuck[j - 1]:
            j -= 1
        assert np.ptp(m_s[j:k]) == 0.0  # frozen over the stick
    steady = simulate(NOMINAL, 6.0, np.linspace(0.0, 300.0, 3001), lower=law)
    w = steady.omega_l[-1]
    assert np.ptp(steady.omega_l[-50:]) < 1e-6
    assert m_s.min() > -1.0 - 1e-4 and steady.z[-1, 3] == pytest.approx(
        float(stribeck_decay(w, law.omega_sl, law.delta_sl)) - 1.0, abs=1e-6)


def test_dwell_stiction_raises_the_break_away_torque():
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, dwell_gain=0.05, dwell_tau=1.0)
    res = simulate(NOMINAL, 1.0, np.linspace(0.0, 30.0, 3001), lower=law)
    first = res.switches[(res.switches.disc == "lower") & (res.switches.from_mode == 0)].t.iloc[0]
    k = np.searchsorted(res.t, first)
    # At break-away the string torque equals the grown static level T_sl + z_d > T_sl.
    assert NOMINAL.k_theta * abs(res.alpha[k]) > NOMINAL.T_sl + 0.03


def test_thermal_state_integrates_the_lower_friction_power():
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, thermal_beta=0.02, thermal_C=10.0)
    res = simulate(NOMINAL, 1.0, np.linspace(0.0, 60.0, 61), lower=law)
    heat = law.thermal_C * res.z[-1, 2]  # no heat loss: C dTheta = lower friction work
    assert 0.0 < heat < res.work_dissipated[-1]


# -- flow(): integration to an event (the shooting of stickslip.continuation) ------------------
def test_flow_stops_at_the_nth_break_away_as_simulate_switches():
    t = np.linspace(0.0, 60.0, 6001)
    res = simulate(NOMINAL, 1.0, t, rtol=RTOL)
    breaks = res.switches[(res.switches.disc == "lower") & (res.switches.from_mode == 0)]
    r = flow(NOMINAL, 1.0, State(), t_end=60.0, stop_switch=("lower", 0, 1), switch_count=3,
             rtol=RTOL)
    assert r.stopped_by == "switch" and r.t == pytest.approx(breaks.t.iloc[2], rel=1e-12)
    assert r.state.mode_l == 1 and r.state.omega_l == 0.0
    # At break-away the string torque equals the static friction level T_sl (eq. 2).
    assert -NOMINAL.k_theta * r.state.alpha == pytest.approx(NOMINAL.T_sl, rel=1e-12)
    # The switches on the way are those of simulate(), and the stick time adds up.
    assert_allclose(r.switch_t, res.switches.t.iloc[:r.switch_t.size], rtol=1e-12)
    sticks = res.switches[res.switches.disc == "lower"].t.to_numpy()[: 2 * 3]
    expected = sticks[0] + (sticks[2] - sticks[1]) + (sticks[4] - sticks[3])
    assert r.stick_time("lower") == pytest.approx(expected, rel=1e-12)
    assert r.stick_time("upper") == 0.0


def test_flow_extrema_and_section_are_exact_on_the_dense_output():
    t = np.arange(0.0, 40.0, 1e-4)
    res = simulate(NOMINAL, 1.0, t, rtol=1e-11, atol=1e-13)
    r = flow(NOMINAL, 1.0, State(), t_end=40.0, rtol=1e-11, atol=1e-13,
             track=("omega_u", "omega_l", "alpha"))
    assert r.stopped_by == "t_end" and r.t == 40.0
    for name, samples in (("omega_u", res.omega_u), ("omega_l", res.omega_l),
                          ("alpha", res.alpha)):
        lo, hi = r.extrema[name]
        assert lo <= samples.min() + 1e-12 and hi >= samples.max() - 1e-12
        assert hi == pytest.approx(samples.max(), abs=1e-6)  # sampled at 10 kHz
    # Stop at the first maximum of omega_l: the rate is 0 there and omega_l is the maximum of
    # the first slip phase.
    r = flow(NOMINAL, 1.0, State(), t_end=40.0, section=PoincareSection.maximum("omega_l"),
             rtol=1e-11, atol=1e-13)
    first_slip = (t < r.t + 1.0) & (t > r.t - 3.0)
    assert r.stopped_by == "section"
    assert r.state.omega_l == pytest.approx(res.omega_l[first_slip].max(), abs=1e-7)
    rate = (-NOMINAL.k_theta * r.state.alpha
            - NOMINAL.lower_friction.slip_torque(r.state.omega_l, 1)) / NOMINAL.J_A
    assert abs(rate) < 1e-9
    # A hyperplane: the first time theta_u reaches 2 rad.
    r = flow(NOMINAL, 1.0, State(), t_end=40.0,
             section=PoincareSection.hyperplane({"theta_u": 1.0}, 2.0), rtol=1e-11,
             atol=1e-13)
    assert r.state.theta_u == pytest.approx(2.0, abs=1e-12)
    assert r.t == pytest.approx(np.interp(2.0, res.theta_u, t), abs=1e-3)


def test_flow_skips_events_in_t_skip_and_holds_modes():
    minimum = PoincareSection.minimum("omega_l")
    start = State(alpha=-1.0, omega_u=2.0, omega_l=2.0)
    first = flow(NOMINAL, 2.0, start, t_end=50.0, section=minimum, rtol=RTOL)
    later = flow(NOMINAL, 2.0, start, t_end=50.0, section=minimum, t_skip=first.t + 0.1,
                 rtol=RTOL)
    assert later.t > first.t + 0.1
    # Held in forward slip, the lower disc passes through omega_l = 0 without sticking, its
    # friction continued smoothly (a "virtual" flow).
    slowing = State(alpha=0.5, omega_u=0.0, omega_l=0.3, mode_l=1)
    held = flow(NOMINAL, 0.0, slowing, t_end=2.0, hold=("lower",), rtol=RTOL)
    free = flow(NOMINAL, 0.0, slowing, t_end=2.0, rtol=RTOL)
    assert held.extrema["omega_l"][0] < 0.0 and not (held.switch_disc == 1).any()
    assert (free.switch_disc == 1).any() and free.extrema["omega_l"][0] >= -1e-12
    with pytest.raises(ValueError, match="hold names discs"):
        flow(NOMINAL, 1.0, State(), t_end=1.0, hold=("middle",))
    with pytest.raises(ValueError, match="stop_switch"):
        flow(NOMINAL, 1.0, State(), t_end=1.0, stop_switch=("lower", 0, 2))
    with pytest.raises(ValueError, match="unknown state component"):
        flow(NOMINAL, 1.0, State(), t_end=1.0, track=("omega_x",))


def test_flow_tracks_friction_states():
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, thermal_beta=0.02, thermal_C=10.0)
    r = flow(NOMINAL, 1.0, State(), t_end=30.0, lower=law, track=("z_l2",), rtol=RTOL)
    res = simulate(NOMINAL, 1.0, np.linspace(0.0, 30.0, 301), lower=law, rtol=RTOL)
    assert r.extrema["z_l2"][1] == pytest.approx(res.z[:, 2].max(), rel=1e-9)


# -- the kernel's pieces: tableau, named slots, compiled friction, entry point, cache guard ------
def test_tableau_is_scipys_dop853_bit_for_bit():
    from scipy.integrate._ivp import dop853_coefficients as scipy_tableau

    from stickslip.simulate import tableau

    for name in ("N_STAGES", "N_STAGES_EXTENDED", "INTERPOLATOR_POWER"):
        assert getattr(tableau, name) == getattr(scipy_tableau, name), name
    for name in ("A", "B", "C", "D", "E3", "E5"):
        ours, theirs = getattr(tableau, name), getattr(scipy_tableau, name)
        assert ours.dtype == theirs.dtype and np.array_equal(ours, theirs), name


def _distinct_law(cls):
    """An instance whose every parameter has its own value (valid for the law's checks)."""
    values = {f.name: 0.1 + 0.01 * i for i, f in enumerate(dataclasses.fields(cls))}
    return cls(**values)


@pytest.mark.parametrize("prefix", list(friction.KERNEL_LAWS))
def test_every_friction_slot_reads_the_field_it_is_named_after(prefix):
    cls = friction.KERNEL_LAWS[prefix]
    law = _distinct_law(cls)
    packed = law.kernel_params()
    fields = [f.name for f in dataclasses.fields(cls)]
    assert packed.shape == (len(fields),)
    for name in fields:
        assert packed[getattr(friction, prefix + name.upper())] == getattr(law, name), name
    # ... and every slot constant of the law names one of its fields.
    slots = {k for k in vars(friction) if k.startswith(prefix) and "_STATE_" not in k}
    assert slots == {prefix + name.upper() for name in fields}


def test_mechanical_slots_read_the_parameters_they_are_named_after():
    p = NOMINAL.replace(c_theta=0.013)
    model = KernelModel.from_parameters(p, p.upper_friction, p.lower_friction)
    for name in layout.MECH_FIELDS:
        slot = getattr(layout, "MECH_" + name.upper())
        assert model.params[layout.MECH, slot] == getattr(p, name), name


def _laws_on_a_grid():
    """The paper's laws at Table 1 and at seeded random parameters, and ExtendedStribeck with
    each effect and all together."""
    rng = np.random.default_rng(13)
    laws = [NOMINAL.lower_friction]
    for _ in range(4):
        T_cl = rng.uniform(0.01, 0.3)
        laws.append(StribeckViscous(T_cl + rng.uniform(0.0, 0.3), T_cl, rng.uniform(0.1, 3.0),
                                    rng.uniform(0.5, 4.0), rng.uniform(0.0, 0.05)))
    effects = [{"ripple": 0.15, "ripple_phase": 0.3, "ripple_order": 2.0},
               {"memory_tau": 0.2}, {"dwell_gain": 0.05, "dwell_tau": 2.0},
               {"thermal_beta": 0.05, "thermal_C": 20.0, "thermal_h": 0.02},
               {"ripple": 0.1, "ripple_phase": 1.0, "memory_tau": 0.1, "dwell_gain": 0.03,
                "thermal_beta": 0.03, "thermal_C": 15.0},
               {"memory_slip": 0.05, "dwell_gain": 0.03, "thermal_beta": 0.03}]
    laws += [ExtendedStribeck.from_law(law, **effect) for law in laws[:3] for effect in effects]
    return laws


def test_compiled_friction_equals_the_models_laws():
    """Slip torque, static limits and the internal states' rates."""
    # The kernel's Stribeck term, exp(delta log x), is not numpy's x**delta to the last bit:
    # they agree to a few ulps of the torque.
    omegas = np.concatenate([-np.geomspace(1e-6, 30.0, 40), [0.0], np.geomspace(1e-6, 30.0, 40)])
    states = [(0.0, 0.0, 0.0, 0.0), (0.7, 0.02, 3.0, -0.3), (-1.5, 0.05, -2.0, -0.8)]
    laws = [NOMINAL.upper_friction, AsymmetricCoulombViscous(0.3, 0.05, 1.0, 0.2)]
    for law in laws + _laws_on_a_grid():
        fp = np.atleast_2d(law.kernel_params())
        for z in states[: 1 + 2 * (law.n_states > 0)]:
            y = np.array([0.0, 0.0, 0.0, 0.0, *z[: law.n_states], 0.0, 0.0])
            for theta in (0.0, 1.3):
                z_arg = z[: law.n_states] or None
                for direction in (1, -1):
                    got = [friction.slip_torque(law.kernel_kind, fp, 0, w, direction, theta, y, 4)
                           for w in omegas]
                    expected = law.slip_torque(omegas, direction, theta, z_arg)
                    assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
                got = friction.static_limits(law.kernel_kind, fp, 0, theta, y, 4)
                assert_allclose(got, law.static_limits(theta, z_arg), rtol=1e-13, atol=1e-15)
                if not law.n_states:
                    continue
                for w, mode in ((0.0, 0), (0.8, 1), (-2.0, -1)):
                    out = np.zeros((1, y.size))
                    friction.state_derivative(law.kernel_kind, fp, 0, w, mode, theta, y, 4,
                                              law.n_states, out, 0)
                    assert_allclose(out[0, 4:4 + law.n_states],
                                    law.state_rates(w, mode, z_arg, theta), rtol=1e-13,
                                    atol=1e-15)


def test_the_public_entry_point_runs_what_simulate_runs():
    schedule = VoltageSchedule.steps([0.0, 12.0], [1.0, 1.8])
    t = np.linspace(0.0, 25.0, 251)
    res = simulate(NOMINAL, schedule, t, initial=State(alpha=-1.0, omega_u=0.5, omega_l=0.5))
    values = {name: getattr(NOMINAL, name) for name in NOMINAL.to_dict() if name != "name"}
    out = integrate(KernelModel.paper(values), [-1.0, 0.5, 0.5, 0.0, 0.0, 0.0], [1, 1],
                    schedule.times, schedule.values, t, t0=0.0, t_end=25.0, rtol=1e-9,
                    atol=1e-12, max_step=stable_max_step(NOMINAL), max_steps=10**6,
                    switch_capacity=2)  # a full switch buffer is enlarged and the run repeated
    assert out.status == layout.OK and out.switch_t.size > 2
    assert np.array_equal(out.y[:, layout.OMEGA_L], res.omega_l)
    assert np.array_equal(out.switch_t, res.switches.t.to_numpy())


class _FakeKernelFunction:
    def __init__(self, cache_path):
        self.stats = SimpleNamespace(cache_path=str(cache_path))
        self.flushed = 0

    def recompile(self):
        self.flushed += 1


def test_a_cache_compiled_under_another_fingerprint_is_flushed(tmp_path):
    functions = [_FakeKernelFunction(tmp_path), _FakeKernelFunction(tmp_path)]
    assert jit.refresh_stale_cache(functions, "a")  # no fingerprint recorded yet
    assert not jit.refresh_stale_cache(functions, "a")
    assert jit.refresh_stale_cache(functions, "b")
    assert [f.flushed for f in functions] == [2, 2]


def test_the_fingerprint_covers_every_kernel_module_and_the_slots(monkeypatch):
    modules = {f.py_func.__module__ for f in jit.KERNEL_FUNCTIONS}
    assert modules <= {m.__name__ for m in driver.KERNEL_MODULES}
    before = jit.fingerprint(driver.KERNEL_MODULES)
    monkeypatch.setattr(friction, "ES_THERMAL_BETA", friction.ES_THERMAL_BETA + 1)
    assert jit.fingerprint(driver.KERNEL_MODULES) != before
