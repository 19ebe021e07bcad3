"""Tests of stickslip.thresholds (Section 4.1 and Appendix A of Mihajlovic et al. 2006).

The references are computed here, independently of the module: the friction laws (3)-(4), their
derivatives, eqs. (7), (9), (11) and the equations of motion (1) are written out again from the
paper, and roots are found by brute force (dense grids with sign changes refined by a bisection
written in this file). Acceptance: the Table 1 thresholds agree to 1e-6 relative.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from stickslip import thresholds as th
from stickslip.model import NOMINAL, Parameters, StribeckViscous

RTOL = 1e-6
POINTS = [f"{x}_{i}" for x in ("omega", "u") for i in ("1", "2", "h1", "h2", "g1", "g2")] + ["u_E"]

# Table 1 of the paper, typed in again.
TABLE1 = {
    "J_u": 0.4765,
    "k_m": 4.3228,
    "T_su": 0.37975,
    "dT_su": -0.00575,
    "b_u": 2.4245,
    "db_u": -0.0084,
    "k_theta": 0.0775,
    "J_A": 0.0414,
    "T_sl": 0.2781,
    "T_cl": 0.0473,
    "omega_sl": 1.4302,
    "delta_sl": 2.0575,
    "b_l": 0.0105,
}


# -- independent reference -----------------------------------------------------------------------
class Reference:
    """Eqs. (3), (4), (7), (11) and (16)-(20) written from the paper, with brute-force roots."""

    def __init__(self, p: dict[str, float]) -> None:
        self.p = dict(p)

    # eq. (4), omega > 0
    def T(self, w):
        p = self.p
        return (
            p["T_cl"]
            + (p["T_sl"] - p["T_cl"]) * np.exp(-((w / p["omega_sl"]) ** p["delta_sl"]))
            + (p["b_l"] * w)
        )

    def dT(self, w):
        p = self.p
        x = w / p["omega_sl"]
        return p["b_l"] - (p["T_sl"] - p["T_cl"]) * p["delta_sl"] / p["omega_sl"] * x ** (
            p["delta_sl"] - 1.0
        ) * np.exp(-(x ** p["delta_sl"]))

    # eq. (3), omega > 0
    def T_u(self, w):
        p = self.p
        return p["T_su"] + p["dT_su"] + (p["b_u"] + p["db_u"]) * w

    def u(self, w):
        return (self.T_u(w) + self.T(w)) / self.p["k_m"]

    def u_E(self):
        p = self.p
        return (p["T_su"] + p["dT_su"] + p["T_sl"]) / p["k_m"]

    def d(self):
        """eq. (11), literally."""
        p = self.p
        Ju, JA, k, b = p["J_u"], p["J_A"], p["k_theta"], p["b_u"] + p["db_u"]
        d1 = -b * JA / Ju
        d2 = -b
        d3 = (-(Ju**2) * k - b**2 * JA) / (2 * Ju * b) + math.sqrt(
            (Ju**2 * k + b**2 * JA) ** 2 - 4 * Ju * JA**2 * k * b**2
        ) / (2 * Ju * b)
        return d1, d2, d3, max(d1, d2, d3)

    def alpha_bounds(self, u_c):
        """eq. (9)."""
        p = self.p
        k, km = p["k_theta"], p["k_m"]
        a_min = max((-km * u_c - (p["T_su"] - p["dT_su"])) / k, -p["T_sl"] / k)
        a_max = min((-km * u_c + (p["T_su"] + p["dT_su"])) / k, p["T_sl"] / k)
        return a_min, a_max


GRID = np.unique(
    np.concatenate([np.geomspace(1e-9, 1.0, 90_001), np.linspace(1e-3, 80.0, 800_001)])
)


def bisect(f, a: float, b: float) -> float:
    fa = f(a)
    for _ in range(300):
        m = 0.5 * (a + b)
        if m in (a, b):
            break
        fm = f(m)
        if fm == 0.0:
            return m
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def brute_roots(f, grid=GRID) -> list[float]:
    v = f(grid)
    idx = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)
    return [
        bisect(lambda w: float(f(np.float64(w))), float(grid[i]), float(grid[i + 1])) for i in idx
    ]


@pytest.fixture(scope="module")
def ref() -> dict[str, float]:
    r = Reference(TABLE1)
    d1, d2, d3, dmin = r.d()
    w1, w2 = brute_roots(r.dT)
    wh1, wh2 = brute_roots(lambda w: r.dT(w) - dmin)
    (wg2,) = [w for w in brute_roots(lambda w: r.T(w) - r.T(w1)) if w > w2]
    return {
        "u_E": r.u_E(),
        "omega_1": w1,
        "omega_2": w2,
        "u_1": r.u(w1),
        "u_2": r.u(w2),
        "omega_h1": wh1,
        "omega_h2": wh2,
        "u_h1": r.u(wh1),
        "u_h2": r.u(wh2),
        "omega_g2": wg2,
        "u_g2": r.u(wg2),
        "d_1": d1,
        "d_2": d2,
        "d_3": d3,
        "d_min": dmin,
        "T_cl_omega_1": r.T(w1),
        "T_cl_omega_2": r.T(w2),
    }


@pytest.fixture(scope="module")
def nominal() -> th.Thresholds:
    return th.compute_thresholds(NOMINAL)


# -- Table 1 against the reference ---------------------------------------------------------------
def test_nominal_is_table1():
    for key, value in TABLE1.items():
        assert getattr(NOMINAL, key) == value, key
    assert NOMINAL.c_theta == 0.0


@pytest.mark.parametrize(
    "key",
    [
        "u_E",
        "omega_1",
        "omega_2",
        "u_1",
        "u_2",
        "omega_h1",
        "omega_h2",
        "u_h1",
        "u_h2",
        "omega_g2",
        "u_g2",
        "d_1",
        "d_2",
        "d_3",
        "d_min",
        "T_cl_omega_1",
        "T_cl_omega_2",
    ],
)
def test_table1_thresholds_match_reference(nominal, ref, key):
    q = getattr(nominal, key)
    assert q.present, q.absent_reason
    assert_allclose(q.value, ref[key], rtol=RTOL, atol=0)


def test_table1_units(nominal):
    assert nominal.u_E.unit == "V" and nominal.u_h2.unit == "V"
    assert nominal.omega_h1.unit == "rad/s" and nominal.d_min.unit == "N m s/rad"
    assert nominal.params.name == "nominal"


def test_u_E_function():
    assert_allclose(th.u_E(NOMINAL), Reference(TABLE1).u_E(), rtol=1e-14)


def test_damping_thresholds_match_paper_and_hurwitz():
    """eq. (11), and d_min is where the eigenvalues of an independently written linearisation
    (state alpha, omega_u, omega_l) cross the imaginary axis."""
    p = TABLE1
    d1, d2, d3, dmin = Reference(p).d()
    got = th.damping_thresholds(NOMINAL)
    assert_allclose([got.d_1, got.d_2, got.d_3, got.d_min], [d1, d2, d3, dmin], rtol=RTOL)
    Ju, JA, k, b = p["J_u"], p["J_A"], p["k_theta"], p["b_u"] + p["db_u"]

    def max_re(d_l):
        A = np.array([[0.0, -1.0, 1.0], [k / Ju, -b / Ju, 0.0], [-k / JA, 0.0, -d_l / JA]])
        return float(np.max(np.linalg.eigvals(A).real))

    lo, hi = -0.05, 0.05
    assert max_re(lo) > 0 > max_re(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max_re(mid) > 0 else (lo, mid)
    assert_allclose(got.d_min, 0.5 * (lo + hi), rtol=1e-6)


def test_table1_is_fig7c_and_omega_g1_absent(nominal, ref):
    assert nominal.friction_type == "7c"
    assert ref["T_cl_omega_2"] < TABLE1["T_sl"] < ref["T_cl_omega_1"]
    for key in ("omega_g1", "u_g1"):
        q = getattr(nominal, key)
        assert q.value is None and not q.present
        assert "min T_cl" in q.absent_reason and "T_sl" in q.absent_reason
    d = nominal.to_dict()["omega_g1"]
    assert d["value"] is None and d["unit"] == "rad/s" and "T_sl" in d["absent_reason"]


def test_table1_ordering(nominal):
    v = {k: getattr(nominal, k).value for k in POINTS}
    assert 0 < v["omega_1"] < v["omega_h1"] < v["omega_h2"] < v["omega_2"] < v["omega_g2"]
    assert v["u_E"] < v["u_1"] < v["u_h1"] < v["u_h2"] < v["u_2"] < v["u_g2"]
    # omega_1 is a small positive velocity: T_cl rises with slope b_l at 0+
    assert v["omega_1"] < 0.1 * TABLE1["omega_sl"]


def test_table1_intervals(nominal, ref):
    iv = nominal.intervals
    inf = math.inf
    assert_allclose(iv.las_isolated, [(ref["u_E"], ref["u_h1"]), (ref["u_h2"], inf)], rtol=RTOL)
    assert_allclose(
        iv.sector_local_isolated, [(ref["u_E"], ref["u_1"]), (ref["u_2"], inf)], rtol=RTOL
    )
    assert_allclose(iv.gas, [(ref["u_g2"], inf)], rtol=RTOL)
    assert_allclose(iv.gas_isolated, [(ref["u_g2"], inf)], rtol=RTOL)
    assert iv.gas_equilibrium_set == ()
    assert_allclose(iv.las_equilibrium_set, [(0.0, ref["u_E"])], rtol=RTOL)
    assert_allclose(iv.equilibrium_set_exists, [(0.0, ref["u_E"])], rtol=RTOL)
    assert_allclose(iv.isolated_equilibria_exist, [(ref["u_E"], inf)], rtol=RTOL)


def test_uniqueness_table1():
    r = Reference(TABLE1)
    w = np.linspace(1e-6, 40, 2_000_001)
    margin = TABLE1["b_u"] + TABLE1["db_u"] + r.dT(w)
    got = th.uniqueness(NOMINAL)
    assert got.holds
    assert_allclose(got.margin, margin.min(), rtol=RTOL)
    assert_allclose(got.omega_worst, w[np.argmin(margin)], rtol=1e-4)


@pytest.mark.parametrize("u_c", [0.0, 0.03, 0.08, 0.12, 0.15, 0.150851])
def test_equilibrium_set(u_c):
    s = th.equilibrium_set(NOMINAL, u_c)
    assert s is not None
    assert_allclose([s.alpha_min, s.alpha_max], Reference(TABLE1).alpha_bounds(u_c), rtol=RTOL)
    assert s.alpha_min <= s.alpha_max


def test_equilibrium_set_outside_range():
    assert th.equilibrium_set(NOMINAL, th.u_E(NOMINAL) * (1 + 1e-9)) is None
    assert th.equilibrium_set(NOMINAL, 5.0) is None
    s = th.equilibrium_set(NOMINAL, th.u_E(NOMINAL))
    assert_allclose([s.alpha_min, s.alpha_max], -TABLE1["T_sl"] / TABLE1["k_theta"], rtol=1e-12)
    with pytest.raises(ValueError, match="u_c"):
        th.equilibrium_set(NOMINAL, -0.1)


# -- isolated equilibria and their linearisation ------------------------------------------------
@pytest.mark.parametrize("u_c", [0.16, 0.5, 1.0, 3.0, 12.0, 40.0])
def test_equilibrium_matches_brute_force(u_c):
    r = Reference(TABLE1)
    (w_ref,) = brute_roots(
        lambda w: TABLE1["k_m"] * u_c - r.T_u(w) - r.T(w), np.linspace(1e-9, 80, 400_001)
    )
    (eq,) = th.equilibrium(NOMINAL, u_c)
    assert_allclose(eq.omega_eq, w_ref, rtol=RTOL)
    assert_allclose(eq.alpha_eq, -r.T(w_ref) / TABLE1["k_theta"], rtol=RTOL)
    assert_allclose(eq.d_l, r.dT(w_ref), rtol=1e-5)


def test_no_isolated_equilibrium_below_u_E():
    assert th.equilibrium(NOMINAL, 0.1) == ()
    assert th.equilibrium(NOMINAL, th.u_E(NOMINAL)) == ()


def test_several_roots_are_all_returned():
    """Small upper viscous friction: the uniqueness condition fails and (6) has two roots."""
    p = NOMINAL.replace(b_u=0.05, db_u=0.0, T_cl=0.0, name="weak-upper-damping")
    q = dict(TABLE1, b_u=0.05, db_u=0.0, T_cl=0.0)
    r = Reference(q)
    u_c = 0.14
    refs = brute_roots(lambda w: q["k_m"] * u_c - r.T_u(w) - r.T(w))
    eqs = th.equilibrium(p, u_c)
    assert len(refs) == 2 and len(eqs) == 2
    assert_allclose([e.omega_eq for e in eqs], refs, rtol=RTOL)
    assert not th.uniqueness(p).holds and th.uniqueness(p).margin < 0
    assert any("uniqueness" in n for n in th.compute_thresholds(p).notes)


@pytest.mark.parametrize("c_theta", [0.0, 0.02])
@pytest.mark.parametrize("u_c", [0.17, 1.0, 5.0])
def test_jacobian_is_finite_difference_of_eq1(c_theta, u_c):
    p = NOMINAL.replace(c_theta=c_theta)
    q = TABLE1
    r = Reference(q)
    (eq,) = th.equilibrium(p, u_c)

    def rhs(x):
        alpha, w_u, alpha_dot = x
        w_l = w_u + alpha_dot
        w_u_dot = (q["k_m"] * u_c + q["k_theta"] * alpha + c_theta * alpha_dot - r.T_u(w_u)) / q[
            "J_u"
        ]
        w_l_dot = (-q["k_theta"] * alpha - c_theta * alpha_dot - r.T(w_l)) / q["J_A"]
        return np.array([alpha_dot, w_u_dot, w_l_dot - w_u_dot])

    x0 = np.array([eq.alpha_eq, eq.omega_eq, 0.0])
    assert_allclose(rhs(x0), 0.0, atol=1e-10)
    h = 1e-6
    J = np.column_stack([(rhs(x0 + h * e) - rhs(x0 - h * e)) / (2 * h) for e in np.eye(3)])
    assert_allclose(eq.jacobian, J, rtol=1e-6, atol=1e-8)
    assert_allclose(
        np.sort_complex(eq.eigenvalues), np.sort_complex(np.linalg.eigvals(J)), atol=1e-6
    )


def test_eigen_and_criterion_agree_away_from_hopf(nominal):
    uE, uh1, uh2 = nominal.u_E.value, nominal.u_h1.value, nominal.u_h2.value
    grid = np.concatenate([np.linspace(uE, 3 * nominal.u_g2.value, 400)[1:], [0.16, 0.17, 0.18]])
    grid = grid[(np.abs(grid - uh1) > 1e-3 * uh1) & (np.abs(grid - uh2) > 1e-3 * uh2)]
    df = th.equilibrium_branch(NOMINAL, grid)
    assert len(df) == len(grid)
    assert (df["stable_eigen"] == df["stable_criterion"]).all()
    inside = (df["u_c"] > uh1) & (df["u_c"] < uh2)
    assert (~df.loc[inside, "stable_eigen"]).all() and df.loc[~inside, "stable_eigen"].all()


def test_eigen_and_criterion_agree_for_heavy_lower_disc():
    """J_A > J_u (not Table 1): criterion (10)-(11) still matches the eigenvalues."""
    p = NOMINAL.replace(J_A=2.0)
    t = th.compute_thresholds(p)
    grid = np.linspace(t.u_E.value, 15.0, 300)[1:]
    grid = grid[np.min(np.abs(grid[:, None] - [t.u_h1.value, t.u_h2.value]), axis=1) > 1e-3]
    df = th.equilibrium_branch(p, grid)
    assert (df["stable_eigen"] == df["stable_criterion"]).all()
    assert not df["stable_eigen"].all() and df["stable_eigen"].any()


def test_string_damping_is_in_the_jacobian_only():
    p = NOMINAL.replace(c_theta=0.05)
    t = th.compute_thresholds(p)
    assert any("c_theta" in n for n in t.notes)
    assert t.d_min.value == th.compute_thresholds(NOMINAL).d_min.value
    (eq0,) = th.equilibrium(NOMINAL, 1.0)
    (eq1,) = th.equilibrium(p, 1.0)
    assert eq0.omega_eq == eq1.omega_eq and eq0.stable_criterion == eq1.stable_criterion
    assert eq1.max_real_eigenvalue < eq0.max_real_eigenvalue  # extra damping


@pytest.mark.parametrize("key, sign_below", [("u_h1", -1), ("u_h2", +1)])
def test_real_part_crosses_zero_at_hopf_points(nominal, key, sign_below):
    u_h = getattr(nominal, key).value
    below = th.equilibrium(NOMINAL, u_h * (1 - 1e-4))[0].max_real_eigenvalue
    above = th.equilibrium(NOMINAL, u_h * (1 + 1e-4))[0].max_real_eigenvalue
    at = th.equilibrium(NOMINAL, u_h)[0].max_real_eigenvalue
    assert np.sign(below) == sign_below and np.sign(above) == -sign_below
    assert abs(at) < 1e-6 * max(abs(below), abs(above))


def test_branch_frame(nominal):
    df = th.equilibrium_branch(NOMINAL, [0.1, 0.2, 2.0])
    assert list(df.columns) == [
        "u_c",
        "root",
        "omega_eq",
        "alpha_eq",
        "stable_eigen",
        "stable_criterion",
        "max_real_eigenvalue",
    ]
    assert df["u_c"].tolist() == [0.2, 2.0]  # no isolated equilibrium at 0.1 V < u_E
    assert df.attrs["units"]["omega_eq"] == "rad/s"
    (eq,) = th.equilibrium(NOMINAL, 2.0)
    assert df["omega_eq"].iloc[1] == eq.omega_eq


# -- other friction types --------------------------------------------------------------------------
def _with(**changes) -> tuple[Parameters, Reference]:
    return NOMINAL.replace(**changes), Reference(dict(TABLE1, **changes))


@pytest.mark.parametrize(
    "changes",
    [{"T_cl": TABLE1["T_sl"], "b_l": 0.05}, {"b_l": 0.5}, {"T_cl": TABLE1["T_sl"], "b_l": 0.0}],
)
def test_fig6_monotone(changes):
    p, _ = _with(**changes)
    t = th.compute_thresholds(p)
    assert t.friction_type == "6"
    for key in ("omega_1", "omega_2", "omega_h1", "omega_h2", "omega_g1", "omega_g2", "u_g2"):
        assert getattr(t, key).value is None and getattr(t, key).absent_reason
    assert t.intervals.gas == ((0.0, math.inf),)
    assert t.intervals.las_isolated == ((t.u_E.value, math.inf),)


def test_fig7a_humped_above_static_level():
    # delta = 2 and b_l = 0.38 (T_sl - T_cl) delta / omega_sl: T_cl(omega_2) > T_sl
    b_l = 0.38 * (TABLE1["T_sl"] - TABLE1["T_cl"]) * 2.0 / TABLE1["omega_sl"]
    p, r = _with(delta_sl=2.0, b_l=b_l)
    t = th.compute_thresholds(p)
    assert t.friction_type == "7a"
    w1, w2 = brute_roots(r.dT)
    assert r.T(w2) > TABLE1["T_sl"]
    (wg1,) = [w for w in brute_roots(lambda w: r.T(w) - r.T(w2)) if w < w1]
    (wg2,) = [w for w in brute_roots(lambda w: r.T(w) - r.T(w1)) if w > w2]
    assert_allclose([t.omega_1.value, t.omega_2.value], [w1, w2], rtol=RTOL)
    assert_allclose([t.omega_g1.value, t.omega_g2.value], [wg1, wg2], rtol=RTOL)
    assert_allclose([t.u_g1.value, t.u_g2.value], [r.u(wg1), r.u(wg2)], rtol=RTOL)
    assert_allclose(t.intervals.gas, [(0.0, r.u(wg1)), (r.u(wg2), math.inf)], rtol=RTOL)
    assert_allclose(t.intervals.gas_equilibrium_set, [(0.0, r.u_E())], rtol=RTOL)


@pytest.mark.parametrize("changes", [{"delta_sl": 0.8}, {"delta_sl": 1.0}, {"b_l": 0.0}])
def test_fig8_stribeck(changes):
    p, r = _with(**changes)
    t = th.compute_thresholds(p)
    assert t.friction_type == "8a"
    assert t.omega_1.value is None and "0+" in t.omega_1.absent_reason
    assert t.omega_g1.value is None
    assert t.intervals.las_equilibrium_set == () and t.intervals.gas_equilibrium_set == ()
    if changes.get("b_l", 1.0) > 0:
        (w2,) = brute_roots(r.dT)
        (wg2,) = [w for w in brute_roots(lambda w: r.T(w) - TABLE1["T_sl"]) if w > w2]
        assert_allclose([t.omega_2.value, t.omega_g2.value], [w2, wg2], rtol=RTOL)
        assert_allclose(t.intervals.gas_isolated, [(r.u(wg2), math.inf)], rtol=RTOL)
    else:  # no positive damping anywhere
        assert t.omega_2.value is None and t.omega_g2.value is None
        assert t.intervals.gas == ()


def test_numerical_derivative_fallback(monkeypatch, nominal):
    """A law without dT_c gets a numerical derivative; the thresholds stay accurate."""
    monkeypatch.delattr(StribeckViscous, "dT_c")
    t = th.compute_thresholds(NOMINAL)
    for key in ("omega_1", "omega_2", "omega_h1", "omega_h2", "omega_g2", "u_h1", "u_h2"):
        assert_allclose(getattr(t, key).value, getattr(nominal, key).value, rtol=1e-8)


# -- properties ----------------------------------------------------------------------------------
@settings(
    max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    T_sl=st.floats(0.15, 0.4),
    ratio=st.floats(0.05, 0.9),
    omega_sl=st.floats(0.5, 3.0),
    delta_sl=st.floats(1.3, 3.0),
    beta=st.floats(0.02, 0.98),
)
def test_threshold_ordering(T_sl, ratio, omega_sl, delta_sl, beta):
    """Perturbations of Table 1's lower friction with b_l = beta * (steepest Stribeck slope),
    so that 0 < beta < 1 gives a humped curve (7a or 7c)."""
    d = delta_sl
    steepest = (
        (1 - ratio) * T_sl * d / omega_sl * ((d - 1) / d) ** ((d - 1) / d) * math.exp(-(d - 1) / d)
    )
    p = NOMINAL.replace(
        T_sl=T_sl, T_cl=ratio * T_sl, omega_sl=omega_sl, delta_sl=d, b_l=beta * steepest
    )
    t = th.compute_thresholds(p)
    assert t.d_min.value < 0
    assert t.friction_type in ("7a", "7c")
    v = {k: getattr(t, k).value for k in POINTS}
    assert 0 < v["omega_1"] < v["omega_2"] < v["omega_g2"]
    assert t.u_E.value < v["u_1"] < v["u_2"] < v["u_g2"]
    law = p.lower_friction
    assert_allclose(law.T_c(v["omega_g2"]), law.T_c(v["omega_1"]), rtol=1e-10)
    assert_allclose(law.dT_c(np.array([v["omega_1"], v["omega_2"]])), 0.0, atol=1e-12)
    assert (t.friction_type == "7a") == (law.T_c(v["omega_2"]) > T_sl)
    if t.friction_type == "7a":
        assert 0 < v["omega_g1"] < v["omega_1"] and t.u_E.value < v["u_g1"] < v["u_1"]
        assert t.intervals.gas[0] == (0.0, v["u_g1"])
    else:
        assert v["omega_g1"] is None and "T_sl" in t.omega_g1.absent_reason
    if t.omega_h1.present:
        assert v["omega_1"] < v["omega_h1"] < v["omega_h2"] < v["omega_2"]
        assert v["u_1"] < v["u_h1"] < v["u_h2"] < v["u_2"]
    else:  # the negative damping never reaches d_min
        w = np.linspace(v["omega_1"], v["omega_2"], 10_001)
        assert law.dT_c(w).min() > t.d_min.value and not t.omega_h2.present
    # (u_g2, inf) within (u_2, inf) within (u_h2, inf): GAS => Lyapunov-local => criterion (10)
    assert t.intervals.gas_isolated[-1] == (v["u_g2"], math.inf)
    assert t.intervals.gas_isolated[-1][0] > t.intervals.sector_local_isolated[-1][0]
    assert t.intervals.sector_local_isolated[-1][0] >= t.intervals.las_isolated[-1][0]


# -- serialisation -------------------------------------------------------------------------------
def test_to_dict_is_json(nominal):
    d = nominal.to_dict()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert back["parameter_set"] == "nominal"
    assert back["friction_type"]["value"] == "7c"
    assert back["u_E"]["unit"] == "V" and back["u_E"]["description"]
    assert_allclose(back["u_E"]["value"], 0.1508513, rtol=1e-6)
    assert back["omega_g1"]["value"] is None and back["omega_g1"]["absent_reason"]
    assert back["intervals"]["gas"]["value"][-1][1] == "inf"
    assert back["intervals"]["las_isolated"]["unit"] == "V"
    assert back["uniqueness"]["holds"] is True
    for key in ("d_1", "d_2", "d_3", "d_min"):
        assert back[key]["unit"] == "N m s/rad"


@pytest.mark.parametrize(
    "changes",
    [{"delta_sl": 0.8}, {"b_l": 0.0}, {"T_cl": TABLE1["T_sl"]}, {"J_A": 2.0, "c_theta": 0.1}],
)
def test_to_dict_is_json_for_other_types(changes):
    json.dumps(th.compute_thresholds(NOMINAL.replace(**changes)).to_dict(), allow_nan=False)
