"""The bifurcation analysis against the thresholds, brute-force simulations and the paper."""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from numpy.testing import assert_allclose
from snakemake.iocontainers import Wildcards
from snakemake.ioutils.lookup import lookup

from stickslip.continuation import (
    LOWER_FRICTION_KEYS,
    ContinuationSettings,
    bifurcation_diagram,
    brute_force_fold,
    brute_force_sweep,
    friction_variant,
    hopf_points,
    load_diagram,
    run_continuation,
    section_state,
    steady_state,
)
from stickslip.continuation.maps import ReturnMaps, Shooting
from stickslip.continuation.starts import from_seed
from stickslip.model import NOMINAL, ExtendedStribeck
from stickslip.report import Section
from stickslip.report.continuation import amplitude_at, report_section
from stickslip.report.diagrams import (
    plot_bifurcation_diagram,
    plot_experiment_overlay,
    plot_overlay,
)
from stickslip.results import (
    DIAGRAM_COLUMNS,
    DIAGRAM_UNITS,
    KIND_EQUILIBRIUM,
    KIND_EQUILIBRIUM_SET,
    KIND_PERIODIC,
    ORBIT_SLIP,
    ORBIT_STICK_SLIP,
)
from stickslip.simulate import State, flow, simulate
from stickslip.thresholds import compute_thresholds, equilibrium, jacobian
from stickslip.workflow import friction_variant_groups, friction_variant_jobs, script_sources

#: The friction variants of the shipped config (Section 4.3).
VARIANTS = {
    "higher_negative_damping": {"T_cl": 0.018437, "omega_sl": 1.4280, "delta_sl": 2.1028},
    "lower_negative_damping": {"T_cl": 0.10661, "omega_sl": 1.4482, "delta_sl": 1.9365},
    "higher_viscous_friction": {"b_l": 0.014903},
    "lower_viscous_friction": {"b_l": 0.0071059},
}


@pytest.fixture(scope="module")
def nominal():
    return bifurcation_diagram(NOMINAL)


@pytest.fixture(scope="module")
def thresholds():
    return compute_thresholds(NOMINAL)


@pytest.fixture(scope="module")
def variants(nominal):
    out = {"nominal": nominal}
    for name, overrides in VARIANTS.items():
        out[name] = bifurcation_diagram(friction_variant(NOMINAL, overrides, name))
    return out


def _periodic(table, branch=None):
    rows = table[table.kind == KIND_PERIODIC]
    return rows if branch is None else rows[rows.branch == branch]


# -- equilibria --------------------------------------------------------------------------------
def test_points_A_B_C_agree_with_the_thresholds(nominal, thresholds):
    pts = nominal.points
    assert pts["A"]["u_c"] == pytest.approx(thresholds.u_E.value, abs=1e-12)
    assert pts["A"]["u_c"] == pytest.approx(0.150851, abs=1e-6)
    # Hopf points from the eigenvalues, independently of criterion (10)-(11): agree to 1e-6 V.
    assert abs(pts["B"]["u_c"] - thresholds.u_h1.value) < 1e-6
    assert abs(pts["C"]["u_c"] - thresholds.u_h2.value) < 1e-6
    assert pts["B"]["omega_l"] == pytest.approx(thresholds.omega_h1.value, rel=1e-8)
    assert pts["C"]["omega_l"] == pytest.approx(thresholds.omega_h2.value, rel=1e-8)
    for key in "BC":  # a complex pair on the imaginary axis
        ev = np.linalg.eigvals(jacobian(NOMINAL, pts[key]["omega_l"]))
        assert np.max(ev.real) == pytest.approx(0.0, abs=1e-10)
        assert np.max(np.abs(ev.imag)) == pytest.approx(pts[key]["frequency"], rel=1e-9)


def test_unstable_equilibria_are_exactly_the_interval_B_C(nominal):
    t = nominal.table
    B, C = nominal.points["B"]["u_c"], nominal.points["C"]["u_c"]
    iso = t[t.kind == KIND_EQUILIBRIUM]
    unstable = iso[~iso.stable]
    assert unstable.u_c.min() == B and unstable.u_c.max() == C
    inside = (iso.u_c > B) & (iso.u_c < C)
    assert (~iso.stable[inside]).all() and iso.stable[(iso.u_c < B) | (iso.u_c > C)].all()
    # Every grid voltage between them is there, and the eigenvalues say the same.
    assert np.diff(np.sort(unstable.u_c)).max() <= nominal.settings.u_step + 1e-12
    interior = iso[(iso.u_c != B) & (iso.u_c != C)]
    assert ((interior.max_real_eigenvalue < 0) == interior.stable).all()
    # The equilibrium set (branch e1) up to A, at omega = 0.
    e1 = t[t.kind == KIND_EQUILIBRIUM_SET]
    assert e1.u_c.max() == nominal.points["A"]["u_c"] and (e1.omega_eq == 0).all()


def test_hopf_points_for_a_set_without_negative_damping_are_absent():
    flat = NOMINAL.replace(T_cl=NOMINAL.T_sl, name="flat")  # T_fl monotone: Fig. 6
    assert hopf_points(flat, 30.0) == []
    d = bifurcation_diagram(flat, ContinuationSettings(u_max=3.0))
    assert _periodic(d.table).empty and d.table.stable.all()
    for key in "BCDE":
        assert d.points[key]["u_c"] is None and d.points[key]["absent_reason"]
    assert any("no stick-slip cycle" in note for note in d.points["notes"])


# -- the periodic branches of Fig. 9 -----------------------------------------------------------
def test_nominal_diagram_has_the_structure_of_fig_9(nominal, thresholds):
    pts, t = nominal.points, nominal.table
    assert pts["B"]["type"] == pts["C"]["type"] == "subcritical Hopf"
    assert pts["D"]["type"] == pts["E"]["type"] == "discontinuous fold"
    # D lies between A and B, E between C and u_g2 and near the 3.8 V of Fig. 12.
    assert pts["A"]["u_c"] < pts["D"]["u_c"] < pts["B"]["u_c"]
    assert pts["C"]["u_c"] < pts["E"]["u_c"] < thresholds.u_g2.value
    assert 3.7 < pts["E"]["u_c"] < 3.95
    branches = pts["branches"]
    assert {b: (v["orbit"], v["start"], v["end"]) for b, v in branches.items()} == {
        "p1": (ORBIT_SLIP, "hopf", "grazing"),
        "p2": (ORBIT_STICK_SLIP, "grazing", "grazing"),
        "p3": (ORBIT_SLIP, "grazing", "hopf"),
    }
    p1, p2, p3 = (_periodic(t, b) for b in ("p1", "p2", "p3"))
    assert not p1.stable.any() and p2.stable.all() and not p3.stable.any()
    assert (p1.stick_fraction == 0).all() and (p3.stick_fraction == 0).all()
    assert (p2.stick_fraction.iloc[1:-1] > 0).all() and (p2.omega_min.iloc[1:-1] == 0).all()
    # The grazing orbits at the ends touch omega_l = 0 tangentially and are found by root
    # finding: 0 to rounding (2.8e-24 rad/s at E with numpy 2.4.6, scipy 1.17.1, numba 0.68.1).
    assert np.abs(p2.omega_min.iloc[[0, -1]]).max() < 1e-12
    # p1 joins B to D, p2 D to E, p3 E to C; the grazing orbits are the folds.
    assert p1.u_c.iloc[0] == pytest.approx(pts["B"]["u_c"], abs=1e-6)
    assert p1.u_c.iloc[-1] == p2.u_c.iloc[0] == pts["D"]["u_c"]
    assert p2.u_c.iloc[-1] == p3.u_c.iloc[0] == pts["E"]["u_c"]
    assert p3.u_c.iloc[-1] == pytest.approx(pts["C"]["u_c"], abs=1e-12)
    assert [g["u_c"] for g in pts["grazing"]] == [pts["D"]["u_c"], pts["E"]["u_c"]]
    # Discontinuous folds: the multipliers jump across the unit circle at the grazing orbits.
    assert p1.max_abs_multiplier.iloc[-1] > 1 > p2.max_abs_multiplier.iloc[0]
    assert p3.max_abs_multiplier.iloc[0] > 1 > p2.max_abs_multiplier.iloc[-1]
    # The resolution: |du_c| <= u_step between neighbouring orbits.
    for b in ("p1", "p2", "p3"):
        assert np.abs(np.diff(_periodic(t, b).u_c)).max() <= nominal.settings.u_step + 1e-9


def test_a_seed_cycle_finds_the_same_diagram_without_the_hopf_points(nominal):
    # Started only from the stick-slip cycle simulated at 1 V, the continuation follows it both
    # ways to the grazing orbits and on along the slip branches: the same D and E.
    from stickslip.continuation.branches import periodic_branches, turning_points
    from stickslip.continuation.maps import Shooting

    paths, _ = periodic_branches(Shooting.of(NOMINAL, nominal.settings), [])
    assert [[seg.kind for seg in path] for path in paths] == [
        [ORBIT_SLIP, ORBIT_STICK_SLIP, ORBIT_SLIP]]
    folds = sorted(f["u_c"] for f in turning_points(paths))
    assert_allclose(folds, [nominal.points["D"]["u_c"], nominal.points["E"]["u_c"]], atol=1e-7)


def test_stick_slip_period_at_1_V(nominal):
    p2 = _periodic(nominal.table, "p2")
    period = np.interp(1.0, p2.u_c, p2.period)
    assert period == pytest.approx(6.6554, abs=2e-3)


def test_multipliers_of_the_smallest_orbit_tend_to_those_of_the_hopf_point(nominal):
    # Near B the orbit's multipliers are 1 and exp(lambda_3 T), lambda_3 the real eigenvalue of
    # the linearisation at B: a check of the finite-difference multipliers of the slip map.
    p1 = _periodic(nominal.table, "p1")
    first = p1.iloc[0]
    assert first.max_abs_multiplier == pytest.approx(1.0, abs=1e-4)
    ev = np.linalg.eigvals(jacobian(NOMINAL, nominal.points["B"]["omega_l"]))
    lam3 = ev[np.argmin(np.abs(ev.imag))].real
    assert first.period == pytest.approx(nominal.points["B"]["period"], rel=1e-3)
    assert math.exp(lam3 * first.period) < 1e-6  # the other multiplier, strongly contracting


def test_unstable_slip_orbit_diverges_at_its_multiplier(nominal):
    # An orbit of p3, restarted from its section point and perturbed: in a plain simulation the
    # deviation of the successive minima of omega_l grows by |mu| per period.
    p3 = _periodic(nominal.table, "p3")
    row = p3.iloc[int(np.argmin(np.abs(p3.u_c - 3.0)))]
    mu = row.max_abs_multiplier
    assert 5 < mu < 50
    x = section_state(NOMINAL, row.section_omega_u, row.section_omega_l)
    t = np.arange(0.0, 4.5 * row.period, 1e-3)

    def minima(state):
        res = simulate(NOMINAL, row.u_c, t, initial=state, rtol=1e-12, atol=1e-14)
        w = res.omega_l
        i = np.flatnonzero((w[1:-1] < w[:-2]) & (w[1:-1] <= w[2:])) + 1
        return w[i][:4]

    exact = minima(x)
    assert_allclose(exact, row.omega_min, atol=1e-6)  # it is periodic
    kicked = minima(State(alpha=x.alpha, omega_u=x.omega_u + 1e-8, omega_l=x.omega_l,
                          mode_l=1))
    dev = np.abs(kicked - exact)
    rate = dev[3] / dev[2]
    assert rate == pytest.approx(mu, rel=0.1)
    assert (np.diff(np.log(dev[1:])) > 0).all()


# -- verification against brute force ---------------------------------------------------------
@pytest.mark.slow
def test_every_stable_orbit_agrees_with_a_long_simulation(nominal):
    stable = _periodic(nominal.table)
    stable = stable[stable.stable].sort_values("u_c")
    stable = stable[stable.stick_fraction > 0]  # the grazing end points have no stick to time
    assert len(stable) > 300
    # A quasi-static up-sweep: each run starts where the previous one ended.
    bf = brute_force_sweep(NOMINAL, stable.u_c.to_numpy(), start="previous", tol=1e-7,
                           t_chunk=30.0)
    # Close to E the basin of the cycle shrinks (the unstable p3 closes in), and the sweep may
    # fall off it; those runs start again near the orbit itself (1e-3 off its section point).
    lost = np.flatnonzero(bf.regime != "stick_slip")
    assert (stable.u_c.to_numpy()[lost] > nominal.points["E"]["u_c"] - 0.01).all()
    assert (stable.u_c.to_numpy()[lost] > nominal.points["D"]["u_c"] + 0.01).all()
    for i in lost:
        row = stable.iloc[i]
        x = section_state(NOMINAL, row.section_omega_u * (1 + 1e-3), 0.0)
        ss = steady_state(NOMINAL, row.u_c, x, tol=1e-7, t_chunk=30.0)
        bf.loc[i, ["regime", "omega_max", "omega_min", "period"]] = (
            ss.regime, ss.omega_max, ss.omega_min, ss.period)
    assert (bf.regime == "stick_slip").all()
    assert_allclose(bf.period.to_numpy(), stable.period.to_numpy(), rtol=1e-3)
    assert_allclose(bf.omega_max.to_numpy(), stable.omega_max.to_numpy(), rtol=1e-3)
    assert_allclose(bf.omega_min.to_numpy(), stable.omega_min.to_numpy(), atol=1e-9)
    # In fact they agree far better than the 0.1 % asked for.
    assert np.max(np.abs(bf.period / stable.period.to_numpy() - 1)) < 1e-6


@pytest.fixture(scope="module")
def with_memory():
    """Table 1 with a friction memory (a lag of 0.15 s, as in the shipped data): its lagged
    velocity is an unknown of the return maps."""
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, memory_tau=0.15)
    return bifurcation_diagram(NOMINAL.with_lower_friction(law).replace(name="memory"))


def _E_against_simulation(d, state: str, nominal, moved: float = 0.05) -> None:
    """Simulated from the followed stick-slip orbit nearest below, stick-slip persists 1e-3 V
    below E and dies out 1e-3 V above it; the memory moves E by ``moved`` [V] at least."""
    E = d.points["E"]["u_c"]
    assert d.points["friction_states"] == [state] and f"section_{state}" in d.table
    assert abs(E - nominal.points["E"]["u_c"]) > moved
    t = d.table
    below = t[(t.orbit == ORBIT_STICK_SLIP) & t.stable & (t.stick_fraction > 0)
              & (t.u_c < E - 1e-3)]
    row = below.loc[below.u_c.idxmax()]
    start = section_state(d.params, row.section_omega_u, 0.0, [row[f"section_{state}"]])
    for du, vibrates in ((-1e-3, True), (1e-3, False)):
        res = simulate(d.params, E + du, np.arange(0.0, 300.0, 0.01), initial=start)
        sw = res.switches
        breakaways = sw.t[(sw.disc == "lower") & (sw.from_mode == 0)].to_numpy()
        assert (breakaways.size > 0 and breakaways[-1] > 290.0) == vibrates, du


def test_fold_E_of_a_law_with_memory_agrees_with_simulation_to_1e_3_V(with_memory, nominal):
    _E_against_simulation(with_memory, "v_f", nominal)


def test_E_of_a_lugre_type_memory_agrees_with_simulation_to_1e_3_V(nominal):
    """Its break-aways restart the state from the static level, so its stick-slip family
    ends where the landing grazes (no slip family carries on from there): that end is E. The
    slip orbits born at C, held through omega_l = 0 beyond their grazing, turn higher up:
    a fold of no orbit of the system, marked virtual and neither D nor E. The family's lower
    end, where it fails too, is D."""
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, memory_slip=0.05)
    d = bifurcation_diagram(NOMINAL.with_lower_friction(law).replace(name="lugre"))
    E, folds = d.points["E"]["u_c"], d.points["folds"]
    assert any(f["virtual"] and f["u_c"] > E for f in folds)
    assert E > max(f["u_c"] for f in folds if not f["virtual"])
    # ... and at its lower end, where it fails too, D.
    assert d.points["D"]["type"] == "end of the stable stick-slip branch"
    assert d.points["D"]["u_c"] < min(f["u_c"] for f in folds if not f["virtual"])
    _E_against_simulation(d, "m_s", nominal, moved=0.01)


def test_the_memory_changes_the_hopf_points_through_the_linearisation(with_memory, nominal):
    """B and C come from the eigenvalues with the lagged velocity; a vanishing lag gives back
    the paper's linearisation."""
    law = with_memory.params.lower_friction
    tiny = NOMINAL.with_lower_friction(ExtendedStribeck.from_law(law, memory_tau=1e-7))
    for w in (0.5, 2.0, 4.0):
        ev = np.linalg.eigvals(jacobian(tiny, w))
        assert_allclose(np.sort(ev[np.argsort(ev.real)[-3:]].real),
                        np.sort(np.linalg.eigvals(jacobian(NOMINAL, w)).real), atol=1e-4)
    assert abs(with_memory.points["C"]["u_c"] - nominal.points["C"]["u_c"]) > 1e-3


def test_a_seed_of_a_law_with_memory_is_solved_at_its_voltage(with_memory):
    """The seed's stick-slip cycle, its lagged velocity an unknown, lies on the followed
    branch at the seed's voltage."""
    d = with_memory
    pt = from_seed(Shooting.of(d.params, d.settings), 1.0)
    assert pt.y.size == 3 and pt.y[-1] == 1.0
    t = d.table
    branch = t[(t.orbit == ORBIT_STICK_SLIP) & t.stable].sort_values("u_c")
    for k, column in enumerate(("section_omega_u", "section_v_f")):
        assert_allclose(pt.y[k], np.interp(1.0, branch.u_c, branch[column]), rtol=1e-4,
                        atol=1e-6)  # v_f has decayed to ~1e-10 rad/s during the stick


def test_position_friction_has_no_periodic_orbits_to_follow():
    law = ExtendedStribeck.from_law(NOMINAL.lower_friction, ripple=0.05)
    with pytest.raises(NotImplementedError, match="angle"):
        ReturnMaps(NOMINAL.with_lower_friction(law), ContinuationSettings())
    # The whole diagram too, before its equilibria (whose linearisation would raise otherwise:
    # a named position friction's extended diagram then falls back to sweeps).
    with pytest.raises(NotImplementedError, match="angle"):
        bifurcation_diagram(NOMINAL.with_lower_friction(law), ContinuationSettings())


@pytest.mark.slow
def test_fold_E_agrees_with_brute_force_sweeps(nominal):
    E = nominal.points["E"]["u_c"]
    grid = np.round(np.arange(np.floor(E * 100) / 100 + 0.05, E - 0.06, -0.01), 2)
    # Downward sweep, each run from rest (the experiments' start): the highest voltage with
    # stick-slip and the one above it bracket E to the 0.01 V of the grid.
    down = brute_force_sweep(NOMINAL, grid, start="rest", tol=1e-4)
    vib = down.u_c[down.regime == "stick_slip"]
    assert len(vib) and (down.regime[down.u_c > vib.max()] == "equilibrium").all()
    estimate = vib.max() + 0.005
    assert abs(estimate - E) <= 0.01
    # A quasi-static up-sweep with adaptive steps approaches E from below.
    lo, hi = brute_force_fold(NOMINAL, 3.80, 3.86, width=1e-3, tol=1e-4)
    assert lo <= E <= hi + 1e-3 and E - lo < 0.01


def test_steady_state_classifies_the_regimes():
    assert steady_state(NOMINAL, 0.1).regime == "stuck"  # below u_E: the equilibrium set
    assert steady_state(NOMINAL, 0.3, t_chunk=5.0, t_max=5.0).regime == ""  # still winding
    eq = steady_state(NOMINAL, 5.0, tol=1e-6)
    assert eq.regime == "equilibrium"
    assert eq.omega_mean == pytest.approx(equilibrium(NOMINAL, 5.0)[0].omega_eq, rel=1e-5)
    ss = steady_state(NOMINAL, 1.0)
    assert ss.regime == "stick_slip" and ss.period == pytest.approx(6.6554, abs=2e-3)


# -- Section 4.3: friction variants ------------------------------------------------------------
def test_friction_variants_move_E_and_the_amplitudes_as_the_paper_concludes(variants):
    E = {name: d.points["E"]["u_c"] for name, d in variants.items()}
    g2 = {name: d.points["checks"]["u_g2"] for name, d in variants.items()}
    for u in (1.0, 3.0):
        amp = {name: amplitude_at(d.table, u) for name, d in variants.items()}
        for order in (("lower_negative_damping", "nominal", "higher_negative_damping"),
                      ("higher_viscous_friction", "nominal", "lower_viscous_friction")):
            # Lower negative damping / higher viscous friction: E lower, amplitudes lower, and
            # u_g2 orders the sets the same way.
            assert [E[n] for n in order] == sorted(E[n] for n in order)
            assert [amp[n] for n in order] == sorted(amp[n] for n in order)
            assert [g2[n] for n in order] == sorted(g2[n] for n in order)
    # The paper's u_g2 values, and Hopf voltages kept for the negative-damping variants.
    assert g2["higher_negative_damping"] == pytest.approx(13.9890, abs=2e-3)
    assert g2["lower_negative_damping"] == pytest.approx(9.2941, abs=2e-3)
    assert g2["higher_viscous_friction"] == pytest.approx(8.8290, abs=2e-3)
    assert g2["lower_viscous_friction"] == pytest.approx(18.3156, abs=2e-3)
    for name in ("higher_negative_damping", "lower_negative_damping"):
        for key in "BC":
            assert variants[name].points[key]["u_c"] == pytest.approx(
                variants["nominal"].points[key]["u_c"], abs=1e-4)
    for d in variants.values():
        assert d.points["E"]["u_c"] < d.points["checks"]["u_g2"]  # u_g2 bounds E


def test_friction_variant_changes_only_the_lower_friction():
    v = friction_variant(NOMINAL, {"b_l": 0.02}, "v")
    assert v.b_l == 0.02 and v.name == "v" and v.J_u == NOMINAL.J_u
    with pytest.raises(ValueError, match="not lower-friction parameters"):
        friction_variant(NOMINAL, {"J_u": 1.0}, "v")


# -- outputs, settings, workflow helpers --------------------------------------------------------
def test_outputs_round_trip(nominal, tmp_path):
    csv, js = nominal.write(tmp_path)
    table, points = load_diagram(tmp_path)
    assert tuple(table.columns) == DIAGRAM_COLUMNS and set(DIAGRAM_UNITS) < set(DIAGRAM_COLUMNS)
    assert set(table.kind) == {KIND_EQUILIBRIUM, KIND_EQUILIBRIUM_SET, KIND_PERIODIC}
    pd.testing.assert_frame_equal(table, nominal.table, check_exact=False, rtol=1e-11)
    raw = json.loads(js.read_text())
    for key in "ABCDE":
        assert {"u_c", "omega_l", "type"} <= set(raw[key]) and raw[key]["u_c"] is not None
    labelled = table[table.label.isin(list("ABCDE"))]
    assert set(labelled.label) == set("ABCDE")
    assert raw["parameters"]["T_sl"] == NOMINAL.T_sl


def test_settings_are_checked():
    with pytest.raises(ValueError, match="unknown continuation setting"):
        ContinuationSettings.from_mapping({"u_stpe": 0.1})
    with pytest.raises(ValueError, match="u_min"):
        ContinuationSettings(u_min=2.0, u_max=1.0)
    s = ContinuationSettings.from_mapping({"u_step": 0.05, "friction_variants": {},
                                           "amplitude_voltages": [1.0]})
    assert s.u_step == 0.05


def test_workflow_variants_from_the_config_block():
    block = {"friction_variants": {"nd": {"base": "nominal", "title": "ND",
                                          "variants": {"low": {"T_cl": 0.1}}}}}
    table = friction_variant_jobs(block, {"nominal": "nominal"}, LOWER_FRICTION_KEYS)
    assert table == {"low": {"group": "nd", "base": "nominal", "base_spec": "nominal",
                             "base_files": [], "overrides": {"T_cl": 0.1}}}
    assert friction_variant_groups(block) == {"nd": {"base": "nominal", "title": "ND",
                                                     "variants": ["low"]}}
    # As the rule continue_variant looks its params up (Snakemake's lookup).
    wildcards = Wildcards(fromdict={"variant": "low"})
    assert lookup(dpath="{variant}/overrides", within=table)(wildcards) == {"T_cl": 0.1}
    assert lookup(dpath="{variant}/base_files", within=table)(wildcards) == []
    with pytest.raises(ValueError, match="not one of the parameter sets"):
        friction_variant_jobs({"friction_variants": {"nd": {"base": "hot", "variants": {}}}},
                              {"nominal": "nominal"}, LOWER_FRICTION_KEYS)
    with pytest.raises(ValueError, match="not lower-friction"):
        friction_variant_jobs({"friction_variants": {"nd": {"base": "nominal",
                                                            "variants": {"x": {"k_m": 1}}}}},
                              {"nominal": "nominal"}, LOWER_FRICTION_KEYS)


def test_figures_and_report_section(variants):
    nominal = variants["nominal"]
    fig = plot_bifurcation_diagram(nominal.table, nominal.points)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    sets = {n: (d.table, d.points) for n, d in variants.items()}
    params = {n: d.params for n, d in variants.items()}
    assert isinstance(plot_overlay(sets, params), Figure)
    experiment = pd.DataFrame({"run": ["a", "b"], "u_c": [1.0, 4.5], "start": ["rest"] * 2,
                               "regime": ["stick_slip", "equilibrium"],
                               "omega_mean": [1.2, 7.8], "omega_max": [5.9, math.nan],
                               "omega_min": [0.0, math.nan], "period": [6.7, math.nan]})
    assert isinstance(plot_experiment_overlay(nominal.table, nominal.points, experiment), Figure)
    groups = {"nd": {"base": "nominal", "title": "ND",
                     "variants": ["higher_negative_damping", "lower_negative_damping"]}}
    section = report_section({"nominal": sets["nominal"]}, {"nominal": fig},
                             variants={n: sets[n] for n in VARIANTS}, groups=groups,
                             conditions={"cond": (nominal.table, nominal.points, experiment)})
    assert isinstance(section, Section)
    titles = [s.title for s in section.subsections]
    assert titles == ["Parameter set: nominal", "Friction variants (Section 4.3)",
                      "Condition: cond"]
    assert "as the paper concludes" in "".join(section.subsections[1].blocks)
    Section.from_dict(section.to_dict())  # serialisable


def test_the_continuation_jobs_run_no_figure_code():
    # A job's package sources are its inputs: the continuation's hold no report code, so a
    # change of a figure reruns the figure rule (which does hold it) and no continuation.
    scripts = Path(__file__).resolve().parents[1] / "workflow" / "scripts"
    science = script_sources(scripts / "continue_orbits.py")
    assert any(s.endswith("continuation/following.py") for s in science)
    assert not any(Path(s).parent.name == "report" for s in science), science
    figure = script_sources(scripts / "plot_bifurcation.py")
    assert any(s.endswith("report/diagrams.py") for s in figure)


def test_run_continuation_resolves_specs_and_overrides(tmp_path):
    d = run_continuation({"base": "nominal"}, "quick", {"u_max": 0.5, "u_step": 0.05,
                                                        "seeds": []},
                         overrides={"b_l": 0.0105})
    d.write(tmp_path)  # the figure is drawn from the files (rule plot_bifurcation)
    fig = plot_bifurcation_diagram(*load_diagram(tmp_path))
    assert d.params.name == "quick" and isinstance(fig, Figure)
    assert d.points["D"]["u_c"] == pytest.approx(0.184625, abs=1e-5)


def test_flow_breakaway_map_is_smooth_with_the_step_limit():
    # The break-away map must be smooth for its finite differences to be the multipliers; the
    # step limit of the continuation (max_step) keeps DOP853 inside its stability region.
    alpha = -NOMINAL.T_sl / NOMINAL.k_theta
    out = []
    for k in range(5):
        r = flow(NOMINAL, 1.0, State(alpha=alpha, omega_u=1.52 + 1e-6 * k, mode_l=1),
                 t_end=100.0, stop_switch=("lower", 0, 1), t_skip=1.0, rtol=1e-11, atol=1e-13,
                 max_step=0.5)
        out.append(r.state.omega_u)
    d = np.diff(out) / 1e-6
    assert np.ptp(d) < 1e-4


def test_stribeck_curve_with_negative_damping_from_zero_fig_8a():
    # delta_sl < 1: infinite negative slope at 0+ (Fig. 8a; an identified model of the shipped
    # data). The equilibria are unstable from A to the only Hopf point C; the stick-slip
    # orbits exist down to A, where their period diverges; the return maps are singular at
    # grazing, so E is the end of the stable stick-slip branch, not a resolved fold.
    p = NOMINAL.replace(J_u=0.49696, T_su=0.37638, dT_su=-0.0057835, b_u=2.42439,
                        db_u=-0.0084714, k_theta=0.078293, J_A=0.042016, T_sl=0.32072,
                        T_cl=0.033498, omega_sl=1.0224, delta_sl=0.67486, b_l=0.011858,
                        name="stribeck")
    d = bifurcation_diagram(p)
    pts = d.points
    assert compute_thresholds(p).friction_type == "8a"
    assert pts["B"]["u_c"] is None and pts["C"]["type"] == "subcritical Hopf"
    iso = d.table[d.table.kind == KIND_EQUILIBRIUM]
    assert not iso.stable[(iso.u_c > pts["A"]["u_c"]) & (iso.u_c < pts["C"]["u_c"])].any()
    assert 3.5 < pts["E"]["u_c"] < 3.7 and pts["E"].get("resolved") is False
    stick = d.table[d.table.orbit == ORBIT_STICK_SLIP]
    assert stick.stable.all() and stick.u_c.min() < pts["A"]["u_c"] + 1e-3
    assert stick.period.max() > 100.0


def test_a_slip_branch_creeping_to_a_homoclinic_end_ends_within_a_bounded_cost():
    # An identified model of the shipped data (cold oil): the slip branch from C turns at
    # 2.70 V and comes back down to 0.16372 V, where its period grows without bound while u_c
    # stops moving (a homoclinic end). It crept on for 800 orbits (17 627 map evaluations, 25 s)
    # before the stall test, which watches the arclength step, ended it.
    p = NOMINAL.replace(J_u=0.490872, T_su=0.374014, dT_su=-0.006041, b_u=2.423972,
                        db_u=-0.008308, k_theta=0.081317, J_A=0.043831, T_sl=0.338155,
                        T_cl=0.066464, omega_sl=0.822831, delta_sl=1.272091, b_l=0.016422,
                        name="cold oil")
    d = bifurcation_diagram(p)
    creeping = [b for b in d.points["branches"].values() if b["end"] == "period diverges"]
    assert len(creeping) == 1 and creeping[0]["orbit"] == ORBIT_SLIP
    assert creeping[0]["u_c_range"][0] == pytest.approx(0.16372, abs=1e-5)
    assert creeping[0]["points"] < 600
    assert d.points["statistics"]["map_evaluations"] < 10_000


def test_a_chattering_return_fails_instead_of_retrying_without_bound():
    # An identified model of a variant protocol (positive voltages only, a hidden string
    # damping): near A the stick-slip branch's trial orbits make the modes chatter, a million
    # switches in 1.2e-7 s; each retry with an 8 times larger switch buffer ran 8 times longer,
    # and the continuation did not end in 15 minutes.
    p = NOMINAL.replace(J_u=0.479127, T_su=0.344924, dT_su=0.0, b_u=2.41918, db_u=0.0,
                        k_theta=0.079113, J_A=0.041491, T_sl=0.231674, T_cl=0.004309,
                        omega_sl=1.192797, delta_sl=0.669012, b_l=0.018947, name="chatter")
    d = bifurcation_diagram(p)
    assert d.points["statistics"]["map_evaluations"] < 5_000
    stick = [b for b in d.points["branches"].values() if b.get("orbit") == ORBIT_STICK_SLIP]
    assert stick and stick[0]["u_c_range"][0] < d.points["A"]["u_c"] + 0.05
