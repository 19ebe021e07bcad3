"""Equilibria, their stability and the friction-dependent voltage thresholds (Section 4.1, App. A).

Mihajlovic et al. (2006), Section 4.1 and Appendix A, for constant input voltages ``u_c > 0``:

- the equilibrium set ``E`` of eqs. (8)-(9), which exists for ``0 <= u_c <= u_E`` (eq. 7);
- the isolated equilibria ``(alpha_eq, omega_eq, 0)`` of eq. (6), their linearisation and its
  eigenvalues, and the local stability criterion (10)-(11), ``d_l > d_min = max(d_1, d_2, d_3)``;
- the velocities where ``dT_cl/domega`` equals ``d_min`` (Hopf points, eq. 16) or 0 (eq. 18), the
  velocities of eq. (17) that bound global asymptotic stability, and the voltages they map to
  through ``u(omega) = (T_cu(omega) + T_cl(omega)) / k_m`` (eqs. 16, 17, 20; :func:`voltage_at`);
- the type of the lower friction curve (Figs. 6, 7a, 7c, 8a) and the voltage intervals of global
  and local asymptotic stability these figures draw (Section 4.1.2, Appendix A);
- the uniqueness condition stated after eq. (7).

``T_cl(omega)`` always means the velocity dependency of eq. (4), ``params.lower_friction.T_c``,
and ``T_cu(omega)`` that of eq. (3), ``params.upper_friction.T_c``, both for ``omega > 0``. The
laws are only used through ``T_c``, ``dT_c`` and ``static_limits()``, so other friction laws plug
in; when a law has no ``dT_c`` (or it raises ``NotImplementedError``) the slope is taken by
finite differences that stay at ``omega > 0`` (fourth-order central with
``h = eps**(1/5) max(omega, 0.1 omega_s)``, second-order forward near 0), and slopes below the
rounding-noise level of that difference count as 0 when signs are inspected. The thresholds are
then accurate to about 1e-9 relative instead of ~1e-13.

Choices made where the paper is silent
--------------------------------------
Velocity range and root bracketing.
    Every velocity threshold is a root on ``omega in (0, inf)``. The lower law's curve is scanned
    on ``[omega_lo, omega_hi]`` with ``omega_lo = 1e-12 omega_s`` and, for the Stribeck law (4),
    ``omega_hi = omega_sl * 800**(1/delta_sl)``: beyond it ``exp(-|omega/omega_sl|**delta_sl)``
    underflows to exactly 0 in double precision, so ``T_cl`` is exactly ``T_cl + b_l omega``
    there (no further extremum or slope crossing can occur). For a law without ``omega_sl`` and
    ``delta_sl`` the scale ``omega_s`` is its attribute ``velocity_scale`` if present, else
    1 rad/s, and ``omega_hi = 1e4 omega_s``; ``omega_max=`` overrides ``omega_hi``. The grid is
    the union of a logarithmic grid (400 points per decade) and a linear grid (4000 points on
    ``[0, min(omega_hi, 50 omega_s)]``). Sign changes on the grid are refined with
    :func:`scipy.optimize.brentq` (``xtol = 1e-14 min(1, omega)``, ``rtol = 4 eps``), which makes
    the roots accurate to ~1e-13 relative. Roots that lie beyond ``omega_hi`` (``omega_g2`` for a
    small ``b_l``, equilibria at large ``u_c``) are bracketed by doubling the upper end, which
    is exact because the curve is monotone there. Consequences: two roots closer together than
    the grid spacing (0.6 % relative) and roots where the function touches zero without changing
    sign are not resolved; features below ``omega_lo`` are treated as lying at ``0+``.
The limit ``omega -> 0+``.
    Torques at ``0+`` come from ``static_limits()`` (eq. 2: ``T_cu(0+) = T_su + dT_su``,
    ``T_cl(0+) = T_sl``); the slope at ``0+`` is the slope at ``omega_lo``.
Negative-damping range and "min T_cl".
    The negative-damping range is the first maximal interval on which ``dT_cl/domega < 0``;
    ``omega_1`` is its start (a + to - sign change of the slope), ``omega_2`` its end (- to +),
    as in eq. (18) and Fig. 18. ``min(T_cl)`` in the classification of Section 4.1.2 is read as
    the minimum of ``T_cl`` over that range, i.e. ``T_cl(omega_2)`` (for a curve of the paper's
    shapes, the global minimum over ``omega > 0`` too). It is compared with ``T_sl = T_cl(0+)``:
    ``T_cl(omega_2) > T_sl`` is type 7a, ``<=`` is type 7c (equality is non-generic).
Friction types (from the sequence of signs of ``dT_cl/domega`` over the scan, zeros dropped).
    ``(+)`` or all zero: ``"6"`` (monotonically non-decreasing, no negative damping);
    ``(+, -, +)``: ``"7a"`` or ``"7c"`` (humped); ``(-, +)``: ``"8a"`` (Stribeck, negative damping
    from ``0+``, positive only at high speed); ``(-)`` (for example ``b_l = 0``, no positive
    damping at all) is also reported as ``"8a"`` (the paper's Stribeck family, with ``omega_2``,
    ``omega_h2``, ``omega_g2`` absent); any other sequence is ``"unclassified"`` and then the
    intervals that the paper derives per type (GAS, equilibrium set) are left empty.
Hopf points (eq. 16).
    ``omega_h1`` is the first velocity where ``dT_cl/domega`` falls through ``d_min``,
    ``omega_h2`` the first one after it (or after ``0+`` if the slope starts below ``d_min``)
    where it rises through ``d_min``. As ``d_min <= 0``, ``omega_1 < omega_h1 < omega_h2 <
    omega_2`` for a humped curve.
``omega_g2`` in the Stribeck case (Fig. 8a).
    Eq. (17) defines ``omega_g2`` by ``T_cl(omega_g2) = T_cl(omega_1)``; without a local maximum
    ``omega_1`` the level that condition (15) has to clear is the static level
    ``T_cl(0+) = T_sl``, so ``T_cl(omega_g2) = T_sl`` with ``omega_g2 > omega_2`` is used (the
    paper's Fig. 8 draws ``u_g2`` without defining it separately).
Criterion (10)-(11).
    It is the Routh-Hurwitz condition of the linearisation for ``c_theta = 0`` (the paper has no
    string damping); the Jacobian and its eigenvalues include ``c_theta``. ``d_3`` is evaluated
    in the algebraically equivalent, cancellation-free form
    ``-2 J_A^2 k_theta b / (X + Y + sqrt((X + Y)^2 - 4 J_u J_A^2 k_theta b^2))`` with
    ``b = b_u + Delta b_u``, ``X = J_u^2 k_theta``, ``Y = b^2 J_A``. For ``J_A > J_u`` the
    discriminant may be negative; the Hurwitz quadratic then has no real root, ``d_3`` is
    reported absent and ``d_min = max(d_1, d_2)``. (With ``c_theta = 0`` the criterion agreed
    with the eigenvalues on 120 000 random ``(J_u, J_A, k_theta, b, d_l)`` samples, including
    ``J_A > J_u`` and negative discriminants.) Only the upper law's constant slope
    ``b_u + Delta b_u`` is supported in (11).
Isolated equilibria.
    Eq. (6) is solved for every ``u_c >= 0``, not only ``u_c > u_E``: the paper's statement that
    isolated equilibria need ``u_c > u_E`` relies on ``T_cu + T_cl`` never dropping below its
    value at ``0+``, which holds under the uniqueness condition but not in general.
    ``stable_eigen`` means ``max Re(lambda) < 0`` (strict); ``stable_criterion`` means
    ``d_l > d_min`` (strict).
Uniqueness.
    The margin is ``min over omega > 0 of (b_u + Delta b_u + dT_cl/domega)`` [N m s/rad] (grid
    minimum refined by a bounded scalar minimisation); uniqueness holds iff it is ``>= 0``.
Voltage intervals.
    Lists of ``(low, high)`` pairs in V, for ``u_c >= 0`` only (lower ends start at 0); whether
    an end point belongs to the interval is not recorded (the paper's intervals are open at the
    thresholds). The criterion intervals are the images, under ``u(omega)``, of the velocity
    intervals where the condition holds, with ``u(0+) = u_E``; they assume uniqueness (a note is
    added when it fails). Unbounded ends are ``float('inf')`` in Python and the string ``"inf"``
    in :meth:`Thresholds.to_dict` (JSON has no infinity; ``null`` is reserved for absent values).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.optimize import brentq, minimize_scalar

from stickslip.model import FrictionLaw, Parameters

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
Interval = tuple[float, float]
Intervals = tuple[Interval, ...]

#: Points per decade of the logarithmic velocity grid.
POINTS_PER_DECADE = 400
#: Points of the linear velocity grid on ``[0, min(omega_hi, 50 omega_s)]``.
LINEAR_POINTS = 4000
#: ``omega_lo = OMEGA_LO_FACTOR * omega_s`` stands for ``0+``.
OMEGA_LO_FACTOR = 1e-12
#: ``exp(-STRIBECK_TAIL_EXPONENT)`` is 0 in double precision.
STRIBECK_TAIL_EXPONENT = 800.0
#: ``omega_hi = GENERIC_RANGE_FACTOR * omega_s`` for laws that are not of Stribeck form.
GENERIC_RANGE_FACTOR = 1e4
#: Maximum number of doublings when a bracket is extended beyond ``omega_hi``.
MAX_DOUBLINGS = 200

INF = math.inf

FRICTION_TYPES: dict[str, str] = {
    "6": "monotonically non-decreasing T_cl, no negative damping (Fig. 6)",
    "7a": "humped: negative damping on (omega_1, omega_2), min T_cl = T_cl(omega_2) > T_sl "
    "(Fig. 7a)",
    "7c": "humped: negative damping on (omega_1, omega_2), min T_cl = T_cl(omega_2) <= T_sl "
    "(Fig. 7c)",
    "8a": "Stribeck: negative damping from omega = 0+, positive damping only at high velocity "
    "(Fig. 8a)",
    "unclassified": "the sign pattern of dT_cl/domega matches none of Figs. 6-8",
}


# -- result objects -------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Quantity:
    """A threshold with its unit; ``value is None`` when it does not exist (``absent_reason``)."""

    value: float | None
    unit: str
    description: str
    absent_reason: str | None = None

    @property
    def present(self) -> bool:
        return self.value is not None

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {
            "value": _json_number(self.value),
            "unit": self.unit,
            "description": self.description,
        }
        if self.absent_reason is not None:
            out["absent_reason"] = self.absent_reason
        return out


@dataclass(frozen=True, slots=True)
class EquilibriumSet:
    """The equilibrium set (8): ``omega_u = omega_l = 0``, ``alpha in [alpha_min, alpha_max]``.

    ``u_c`` [V]; ``alpha_min``, ``alpha_max`` [rad] (eq. 9).
    """

    u_c: float
    alpha_min: float
    alpha_max: float


@dataclass(frozen=True, slots=True)
class DampingThresholds:
    """``d_1, d_2, d_3, d_min`` of eq. (11) [N m s/rad]; ``d_3`` is None when not real."""

    d_1: float
    d_2: float
    d_3: float | None
    d_min: float
    d_3_absent_reason: str | None = None


@dataclass(frozen=True, slots=True, eq=False)
class Equilibrium:
    """An isolated equilibrium ``x_eq = (alpha_eq, omega_eq, 0)`` of eq. (1) and its stability.

    Attributes
    ----------
    u_c : float
        Constant input voltage [V].
    omega_eq : float
        Velocity of both discs [rad/s], a root of the first eq. of (6).
    alpha_eq : float
        String twist [rad], second eq. of (6): ``-T_cl(omega_eq) / k_theta``.
    d_l : float
        ``dT_cl/domega`` at ``omega_eq`` [N m s/rad] (eq. 10).
    jacobian : ndarray, shape (3, 3)
        Linearisation of (1) in ``x = [alpha, omega_u, alpha_dot]`` [1/s, rad/s^2 per unit].
    eigenvalues : ndarray of complex, shape (3,)
        Eigenvalues of ``jacobian`` [1/s].
    max_real_eigenvalue : float
        ``max Re(eigenvalues)`` [1/s].
    stable_eigen : bool
        Local asymptotic stability by eigenvalues (``max_real_eigenvalue < 0``).
    stable_criterion : bool
        Local asymptotic stability by criterion (10): ``d_l > d_min`` (derived for
        ``c_theta = 0``).
    """

    u_c: float
    omega_eq: float
    alpha_eq: float
    d_l: float
    jacobian: FloatArray
    eigenvalues: npt.NDArray[np.complex128]
    max_real_eigenvalue: float
    stable_eigen: bool
    stable_criterion: bool


@dataclass(frozen=True, slots=True)
class Uniqueness:
    """The condition after eq. (7): ``-b_u - Delta b_u - dT_cl/domega <= 0`` for all omega > 0.

    ``margin = min_omega (b_u + Delta b_u + dT_cl/domega)`` [N m s/rad], attained at
    ``omega_worst`` [rad/s]; ``holds`` iff ``margin >= 0``.
    """

    holds: bool
    margin: float
    omega_worst: float


INTERVAL_DESCRIPTIONS: dict[str, str] = {
    "equilibrium_set_exists": "the equilibrium set E (8)-(9) exists: 0 <= u_c <= u_E",
    "isolated_equilibria_exist": "eq. (6) has a root omega_eq > 0 (u_c >= inf of u(omega))",
    "gas": "global asymptotic stability of the equilibria (set or isolated) as drawn in "
    "Figs. 6-8 (Appendix A); e.g. (0, u_g1) U (u_g2, inf) for type 7a",
    "gas_isolated": "global asymptotic stability of the isolated equilibria (incremental "
    "sector condition (15) for all omega, Appendix A)",
    "gas_equilibrium_set": "global asymptotic stability of the equilibrium set (Appendix A, "
    "refs. [23, 24]): types 6 and 7a only",
    "las_equilibrium_set": "local asymptotic stability of the equilibrium set (Appendix A): "
    "types 6, 7a, 7c; for 8a only Lyapunov stability of its interior points",
    "lyapunov_stable_equilibrium_set": "Lyapunov stability of (at least) the interior points of "
    "the equilibrium set (Appendix A)",
    "las_isolated": "local asymptotic stability of the isolated equilibria by criterion (10) "
    "(d_l > d_min; c_theta = 0): e.g. (u_E, u_h1) U (u_h2, inf)",
    "sector_local_isolated": "Lyapunov-based (local) asymptotic stability of the isolated "
    "equilibria, dT_cl/domega > 0 at omega_eq (eqs. 19, 21): e.g. (u_E, u_1) U (u_2, inf)",
}


@dataclass(frozen=True, slots=True)
class StabilityIntervals:
    """Voltage intervals [V] of existence and stability (Figs. 6-8, Appendix A).

    Each field is a tuple of ``(low, high)`` pairs with ``high`` possibly ``inf``; see
    :data:`INTERVAL_DESCRIPTIONS` (and :meth:`Thresholds.to_dict`) for their meaning.
    """

    equilibrium_set_exists: Intervals
    isolated_equilibria_exist: Intervals
    gas: Intervals
    gas_isolated: Intervals
    gas_equilibrium_set: Intervals
    las_equilibrium_set: Intervals
    lyapunov_stable_equilibrium_set: Intervals
    las_isolated: Intervals
    sector_local_isolated: Intervals

    def to_dict(self) -> dict[str, object]:
        return {
            key: {
                "value": [[_json_number(lo), _json_number(hi)] for lo, hi in getattr(self, key)],
                "unit": "V",
                "description": desc,
            }
            for key, desc in INTERVAL_DESCRIPTIONS.items()
        }


_QUANTITY_FIELDS = (
    "u_E",
    "omega_1",
    "omega_2",
    "u_1",
    "u_2",
    "T_cl_omega_1",
    "T_cl_omega_2",
    "omega_h1",
    "omega_h2",
    "u_h1",
    "u_h2",
    "omega_g1",
    "omega_g2",
    "u_g1",
    "u_g2",
    "d_1",
    "d_2",
    "d_3",
    "d_min",
)


@dataclass(frozen=True, slots=True)
class Thresholds:
    """All thresholds of Section 4.1 and Appendix A for one parameter set.

    Every velocity is in rad/s, every voltage in V, every torque in N m, every damping in
    N m s/rad; an absent point has ``value is None`` and an ``absent_reason``.
    ``T_cl_omega_1 = T_cl(omega_1)`` and ``T_cl_omega_2 = T_cl(omega_2)`` are the local extrema
    of the lower friction curve that decide between Figs. 7a and 7c. ``omega_scan`` is the scanned
    velocity range ``(omega_lo, omega_hi)`` (see the module docstring).
    """

    params: Parameters
    friction_type: str
    friction_type_description: str
    u_E: Quantity
    omega_1: Quantity
    omega_2: Quantity
    u_1: Quantity
    u_2: Quantity
    T_cl_omega_1: Quantity
    T_cl_omega_2: Quantity
    omega_h1: Quantity
    omega_h2: Quantity
    u_h1: Quantity
    u_h2: Quantity
    omega_g1: Quantity
    omega_g2: Quantity
    u_g1: Quantity
    u_g2: Quantity
    d_1: Quantity
    d_2: Quantity
    d_3: Quantity
    d_min: Quantity
    uniqueness: Uniqueness
    intervals: StabilityIntervals
    omega_scan: tuple[float, float]
    notes: tuple[str, ...]

    def to_dict(self) -> dict[str, object]:
        """JSON-serialisable dict (``json.dumps(..., allow_nan=False)`` works).

        ``{"parameter_set", "parameters", "friction_type", <each threshold>: {value, unit,
        description[, absent_reason]}, "uniqueness", "intervals", "omega_scan", "notes",
        "conventions"}``; infinite interval ends are the string ``"inf"``.
        """
        out: dict[str, object] = {
            "parameter_set": self.params.name,
            "parameters": self.params.to_dict(),
            "friction_type": {
                "value": self.friction_type,
                "description": self.friction_type_description,
            },
        }
        for key in _QUANTITY_FIELDS:
            out[key] = getattr(self, key).to_dict()
        out["uniqueness"] = {
            "holds": bool(self.uniqueness.holds),
            "margin": {
                "value": _json_number(self.uniqueness.margin),
                "unit": "N m s/rad",
                "description": "min over omega > 0 of b_u + Delta b_u + dT_cl/domega; the "
                "equilibrium of (6) is unique per u_c if >= 0 (condition after eq. 7)",
            },
            "omega_worst": {
                "value": _json_number(self.uniqueness.omega_worst),
                "unit": "rad/s",
                "description": "velocity at which the margin is attained",
            },
        }
        out["intervals"] = self.intervals.to_dict()
        out["omega_scan"] = {
            "value": [_json_number(v) for v in self.omega_scan],
            "unit": "rad/s",
            "description": "scanned velocity range (omega_lo stands for 0+; beyond omega_hi "
            "the curve is monotone and brackets are extended by doubling)",
        }
        out["notes"] = list(self.notes)
        out["conventions"] = {
            "infinity": 'unbounded interval ends are the string "inf"',
            "absent": "value null with an absent_reason",
            "intervals": "[low, high] pairs in V; end points are thresholds, open or closed "
            "not distinguished",
        }
        return out


# -- friction-law helpers -------------------------------------------------------------------------
def _json_number(x: float | None) -> float | str | None:
    if x is None:
        return None
    x = float(x)
    if math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


_FD_CENTRAL = float(np.finfo(float).eps ** 0.2)
_FD_FORWARD = float(np.finfo(float).eps ** (1.0 / 3.0))
_EPS = float(np.finfo(float).eps)


def _fd_steps(law: FrictionLaw, w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Step sizes and a central-stencil mask for the numerical slope."""
    scale = _velocity_range(law, None)[0]
    h = _FD_CENTRAL * np.maximum(w, 0.1 * scale)
    central = w > 4.0 * h
    h = np.where(central, h, _FD_FORWARD * np.maximum(w, 0.1 * scale))
    return h, central


def _numerical_slope(law: FrictionLaw, omega: ArrayLike) -> FloatArray:
    """``dT_c/domega`` for omega > 0 by finite differences that never reach omega <= 0.

    Fourth-order central differences with ``h = eps**(1/5) max(omega, 0.1 omega_s)`` where
    ``omega > 4 h``; second-order forward differences with ``h = eps**(1/3) max(omega,
    0.1 omega_s)`` closer to 0.
    """
    w = np.asarray(omega, dtype=float)
    h, central = _fd_steps(law, w)

    def f(x: FloatArray) -> FloatArray:
        return np.asarray(law.T_c(x), dtype=float)

    wc = np.where(central, w, 4.0 * h + w)  # keep the central stencil positive everywhere
    c = (-f(wc + 2 * h) + 8 * f(wc + h) - 8 * f(wc - h) + f(wc - 2 * h)) / (12 * h)
    fw = (-3 * f(w) + 4 * f(w + h) - f(w + 2 * h)) / (2 * h)
    return np.where(central, c, fw)


def _numerical_slope_noise(law: FrictionLaw, omega: ArrayLike) -> FloatArray:
    """Rounding-noise level of :func:`_numerical_slope` (slopes below it count as 0)."""
    w = np.asarray(omega, dtype=float)
    h, _ = _fd_steps(law, w)
    return 20.0 * _EPS * np.abs(np.asarray(law.T_c(w + 2 * h), dtype=float)) / h


def _has_analytic_slope(law: FrictionLaw) -> bool:
    analytic = getattr(law, "dT_c", None)
    if analytic is None:
        return False
    try:
        analytic(np.array([1.0]))
    except NotImplementedError:
        return False
    return True


def _slope_function(law: FrictionLaw) -> Callable[[ArrayLike], FloatArray]:
    """``dT_c/domega`` for omega > 0: the law's ``dT_c`` or a numerical derivative."""
    if _has_analytic_slope(law):
        return lambda w: np.asarray(law.dT_c(w), dtype=float)
    return lambda w: _numerical_slope(law, w)


def _denoise(values: FloatArray, noise: FloatArray | None) -> FloatArray:
    if noise is None:
        return values
    return np.where(np.abs(values) <= noise, 0.0, values)


def _velocity_range(law: FrictionLaw, omega_max: float | None) -> tuple[float, float, float]:
    """``(omega_s, omega_lo, omega_hi)`` of the scan (module docstring)."""
    omega_sl = getattr(law, "omega_sl", None)
    delta_sl = getattr(law, "delta_sl", None)
    if omega_sl is not None and delta_sl is not None:
        scale = float(omega_sl)
        hi = scale * STRIBECK_TAIL_EXPONENT ** (1.0 / float(delta_sl))
    else:
        scale = float(getattr(law, "velocity_scale", 1.0))
        hi = GENERIC_RANGE_FACTOR * scale
    lo = OMEGA_LO_FACTOR * scale
    if omega_max is not None:
        if not (np.isfinite(omega_max) and omega_max > lo):
            raise ValueError(f"omega_max must be finite and > {lo:g} rad/s, got {omega_max!r}")
        hi = float(omega_max)
    return scale, lo, hi


def _grid(scale: float, lo: float, hi: float) -> FloatArray:
    n_log = int(math.ceil(math.log10(hi / lo) * POINTS_PER_DECADE)) + 1
    log_part = np.geomspace(lo, hi, n_log)
    lin_part = np.linspace(0.0, min(hi, 50.0 * scale), LINEAR_POINTS + 1)[1:]
    grid = np.unique(np.concatenate([log_part, lin_part]))
    return grid[(grid >= lo) & (grid <= hi)]


def _brentq(f: Callable[[float], float], a: float, b: float) -> float:
    """Root of ``f`` in ``[a, b]`` to ``xtol = 1e-14 min(1, a)``, ``rtol = 4 eps``.

    If rounding makes the scalar evaluation disagree with the grid's sign change (both ends
    of one sign), the end with the smaller ``|f|`` is returned: the root is within rounding
    noise of it.
    """
    fa, fb = f(a), f(b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa > 0) == (fb > 0):
        return a if abs(fa) <= abs(fb) else b
    xtol = max(1e-14 * min(1.0, abs(a)), 1e-300)
    return float(brentq(f, a, b, xtol=xtol, rtol=4 * _EPS, maxiter=500))


def _check_finite(values: FloatArray, what: str) -> None:
    if np.any(np.isnan(values)):
        raise ValueError(f"{what} is NaN somewhere on the velocity scan; check the friction law")


def _sign_runs(values: FloatArray) -> tuple[int, ...]:
    s = np.sign(values)
    s = s[s != 0]
    if s.size == 0:
        return ()
    keep = np.concatenate([[True], s[1:] != s[:-1]])
    return tuple(int(v) for v in s[keep])


def _crossings(
    f: Callable[[float], float], grid: FloatArray, values: FloatArray
) -> list[tuple[float, int]]:
    """Sign changes of ``values`` on ``grid``, refined by brentq: ``(root, +1 up / -1 down)``."""
    s = np.sign(values)
    nz = np.flatnonzero(s != 0)
    if nz.size < 2:
        return []
    change = np.flatnonzero(s[nz[1:]] != s[nz[:-1]])
    out: list[tuple[float, int]] = []
    for c in change:
        i, j = int(nz[c]), int(nz[c + 1])
        if j == i + 1:
            root = _brentq(f, float(grid[i]), float(grid[j]))
        else:  # exact zeros between two nonzero values
            root = 0.5 * float(grid[i + 1] + grid[j - 1])
        out.append((root, int(s[j])))
    return out


def _first_root_above(
    f: Callable[[float], float], start: float, grid: FloatArray, values: FloatArray
) -> float | None:
    """First root of ``f`` above ``start`` where ``f`` goes from < 0 to >= 0; brackets beyond
    the grid are extended by doubling. ``values = f(grid)``; ``f(start) < 0`` is required."""
    idx = np.flatnonzero((grid > start) & (values >= 0))
    if idx.size:
        j = int(idx[0])
        a = max(start, float(grid[j - 1])) if j > 0 else start
        return _brentq(f, a, float(grid[j])) if values[j] > 0 else float(grid[j])
    a = float(grid[-1])
    for _ in range(MAX_DOUBLINGS):
        b = 2.0 * a
        if f(b) >= 0:
            return _brentq(f, a, b)
        a = b
    return None


def _upper_slope(params: Parameters) -> float:
    """The constant slope ``b_u + Delta b_u`` of ``T_cu`` for omega > 0 (eq. 3)."""
    slope = _slope_function(params.upper_friction)(np.geomspace(1e-3, 1e3, 7))
    ref = float(slope[0])
    if np.ptp(slope) > 1e-9 * max(abs(ref), 1e-300):
        raise ValueError(
            "eq. (11) and the thresholds assume an upper friction linear in omega for omega > 0 "
            "(eq. 3); the upper law's slope varies with omega"
        )
    return ref


# -- the paper's formulas -------------------------------------------------------------------------
def u_E(params: Parameters) -> float:
    """Voltage above which isolated equilibria exist, eq. (7) [V].

    ``u_E = (T_cu(0+) + T_cl(0+)) / k_m = (T_su + Delta T_su + T_sl) / k_m``, with the 0+ values
    taken from the laws' ``static_limits()``.
    """
    return (params.upper_friction.static_limits()[1] + params.lower_friction.static_limits()[1]) / (
        params.k_m
    )


def voltage_at(params: Parameters, omega: ArrayLike) -> FloatArray:
    """``u(omega) = (T_cu(omega) + T_cl(omega)) / k_m`` [V] for omega > 0 (eqs. 16, 17, 20).

    The voltage at which ``omega`` is the equilibrium velocity (first eq. of 6).
    """
    w = np.asarray(omega, dtype=float)
    if np.any(w <= 0):
        raise ValueError("voltage_at needs omega > 0 [rad/s]; u(0+) is u_E (eq. 7)")
    return (
        np.asarray(params.upper_friction.T_c(w)) + np.asarray(params.lower_friction.T_c(w))
    ) / params.k_m


def _check_voltage(u_c: float) -> float:
    u = float(u_c)
    if not np.isfinite(u) or u < 0:
        raise ValueError(
            f"u_c must be a finite voltage >= 0 [V], got {u_c!r} (Section 4.1 treats u_c > 0 only)"
        )
    return u


def equilibrium_set(params: Parameters, u_c: float) -> EquilibriumSet | None:
    """The equilibrium set (8) with the bounds (9), for ``0 <= u_c <= u_E``.

    ``alpha_min = max((-k_m u_c + T_fu_min) / k_theta, -T_fl_max / k_theta)``,
    ``alpha_max = min((-k_m u_c + T_fu_max) / k_theta, -T_fl_min / k_theta)``, with the static
    intervals ``[T_fu_min, T_fu_max] = [-(T_su - Delta T_su), T_su + Delta T_su]`` and
    ``[T_fl_min, T_fl_max] = [-T_sl, T_sl]`` of eq. (2) (``static_limits()``).

    Parameters
    ----------
    params : Parameters
    u_c : float
        Constant voltage [V], ``>= 0``.

    Returns
    -------
    EquilibriumSet or None
        None for ``u_c > u_E``: there the bounds (9) cross (``alpha_min > alpha_max``) and the
        set is empty. At ``u_c = u_E`` the set is the single point ``alpha = -T_sl/k_theta``.

    Raises
    ------
    ValueError
        For negative or non-finite ``u_c``.
    """
    u = _check_voltage(u_c)
    uE = u_E(params)
    if u > uE:
        return None
    fu_lo, fu_hi = params.upper_friction.static_limits()
    fl_lo, fl_hi = params.lower_friction.static_limits()
    k, km = params.k_theta, params.k_m
    a_min = max((fu_lo - km * u) / k, -fl_hi / k)
    a_max = min((fu_hi - km * u) / k, -fl_lo / k)
    if a_min > a_max:  # rounding at u_c = u_E
        a_min = a_max = 0.5 * (a_min + a_max)
    return EquilibriumSet(u_c=u, alpha_min=a_min, alpha_max=a_max)


def damping_thresholds(params: Parameters) -> DampingThresholds:
    """``d_1, d_2, d_3`` and ``d_min = max(d_1, d_2, d_3)`` of eq. (11) [N m s/rad].

    With ``b = b_u + Delta b_u``: ``d_1 = -b J_A / J_u``, ``d_2 = -b`` and ``d_3`` the larger
    root of the Hurwitz condition ``a_2 a_1 > a_0`` of the ``c_theta = 0`` linearisation,
    evaluated without cancellation (module docstring). ``d_3`` is None when the discriminant of
    (11) is negative (only possible for ``J_A > J_u``); then ``d_min = max(d_1, d_2)``.
    """
    Ju, JA, k = params.J_u, params.J_A, params.k_theta
    b = _upper_slope(params)
    d1 = -b * JA / Ju
    d2 = -b
    X = Ju**2 * k
    Y = b**2 * JA
    disc = (X + Y) ** 2 - 4.0 * Ju * JA**2 * k * b**2
    if disc < 0:
        reason = (
            f"the discriminant of eq. (11) is negative ({disc:.6g}), so the Hurwitz condition "
            "a_2 a_1 > a_0 imposes no bound on d_l (possible only for J_A > J_u)"
        )
        return DampingThresholds(d1, d2, None, max(d1, d2), reason)
    d3 = -2.0 * JA**2 * k * b / (X + Y + math.sqrt(disc))
    return DampingThresholds(d1, d2, d3, max(d1, d2, d3))


def jacobian(params: Parameters, omega_eq: float) -> FloatArray:
    """Linearisation of eq. (1) in ``x = [alpha, omega_u, alpha_dot]`` at ``(alpha_eq, omega_eq,
    0)``, ``omega_eq > 0``.

    With ``d_u = dT_cu/domega``, ``d_l = dT_cl/domega`` at ``omega_eq`` and the string damping
    ``c = c_theta`` (torque ``c (omega_l - omega_u) = c alpha_dot`` on the upper disc, its
    negative on the lower)::

        alpha'   = alpha_dot
        omega_u' = (k_theta alpha + c alpha_dot - d_u omega_u) / J_u
        alpha''  = -omega_u' + (-k_theta alpha - c alpha_dot - d_l (omega_u + alpha_dot)) / J_A

    in deviations from the equilibrium. The Jacobian does not depend on ``u_c`` except through
    ``omega_eq``.
    """
    w = float(omega_eq)
    if not w > 0:
        raise ValueError(f"omega_eq must be > 0 [rad/s], got {omega_eq!r}")
    d_u = float(_slope_function(params.upper_friction)(w))
    d_l = float(_slope_function(params.lower_friction)(w))
    Ju, JA, k, c = params.J_u, params.J_A, params.k_theta, params.c_theta
    return np.array(
        [
            [0.0, 0.0, 1.0],
            [k / Ju, -d_u / Ju, c / Ju],
            [-k / Ju - k / JA, d_u / Ju - d_l / JA, -c / Ju - c / JA - d_l / JA],
        ]
    )


class _Context:
    """Velocity grid and the curves on it, shared by the functions of this module."""

    def __init__(self, params: Parameters, omega_max: float | None = None) -> None:
        self.params = params
        self.upper = params.upper_friction
        self.lower = params.lower_friction
        self.scale, self.lo, self.hi = _velocity_range(self.lower, omega_max)
        self.grid = _grid(self.scale, self.lo, self.hi)
        self.dT = _slope_function(self.lower)
        self.T_grid = np.asarray(self.lower.T_c(self.grid), dtype=float)
        self.dT_grid = self.dT(self.grid)
        self.noise = (
            None
            if _has_analytic_slope(self.lower)
            else _numerical_slope_noise(self.lower, self.grid)
        )
        self.S_grid = self.T_grid + np.asarray(self.upper.T_c(self.grid), dtype=float)
        _check_finite(self.T_grid, "T_cl")
        _check_finite(self.dT_grid, "dT_cl/domega")
        self.T0 = float(self.lower.static_limits()[1])
        self.S0 = float(self.upper.static_limits()[1]) + self.T0
        self.damping = damping_thresholds(params)

    def T(self, w: float) -> float:
        return float(self.lower.T_c(w))

    def slope(self, w: float) -> float:
        return float(self.dT(w))

    def S(self, w: float) -> float:
        return float(self.upper.T_c(w)) + float(self.lower.T_c(w))

    def velocities(self, u_c: float) -> list[float]:
        """All roots omega > 0 of the first eq. of (6), ascending."""
        target = self.params.k_m * u_c

        def F(w: float) -> float:
            return target - (self.S0 if w == 0.0 else self.S(w))

        pts = np.concatenate([[0.0], self.grid])
        vals = np.concatenate([[target - self.S0], target - self.S_grid])
        roots = [r for r, _ in _crossings(F, pts, vals) if r > 0]
        if vals[-1] > 0:  # the last root lies beyond omega_hi
            a = float(pts[-1])
            for _ in range(MAX_DOUBLINGS):
                b = 2.0 * a
                if F(b) < 0:
                    roots.append(_brentq(F, a, b))
                    break
                a = b
            else:
                raise ValueError(
                    f"no equilibrium velocity below {a:g} rad/s for u_c = {u_c} V: the friction "
                    "torques T_cu + T_cl do not grow with velocity"
                )
        return roots

    def equilibrium(self, u_c: float, omega_eq: float) -> Equilibrium:
        J = jacobian(self.params, omega_eq)
        eig = np.linalg.eigvals(J)
        max_re = float(np.max(eig.real))
        d_l = self.slope(omega_eq)
        return Equilibrium(
            u_c=u_c,
            omega_eq=omega_eq,
            alpha_eq=-self.T(omega_eq) / self.params.k_theta,
            d_l=d_l,
            jacobian=J,
            eigenvalues=eig,
            max_real_eigenvalue=max_re,
            stable_eigen=bool(max_re < 0.0),
            stable_criterion=bool(d_l > self.damping.d_min),
        )

    def equilibria(self, u_c: float) -> tuple[Equilibrium, ...]:
        return tuple(self.equilibrium(u_c, w) for w in self.velocities(u_c))

    def u(self, w: float) -> float:
        """``u(omega)`` with ``u(0) = u_E`` and ``u(inf) = inf``."""
        if w == 0.0:
            return self.S0 / self.params.k_m
        if math.isinf(w):
            return INF
        return self.S(w) / self.params.k_m

    def segments(self, values: FloatArray, crossings: list[tuple[float, int]]) -> Intervals:
        """Voltage images of the velocity intervals where ``values > 0``."""
        runs = _sign_runs(values)
        if not runs:
            return ()
        edges = [0.0] + [r for r, _ in crossings] + [INF]
        if len(edges) != len(runs) + 1:  # pragma: no cover - consistent by construction
            raise RuntimeError("sign runs and crossings disagree")
        out = []
        for sign, a, b in zip(runs, edges[:-1], edges[1:], strict=True):
            if sign > 0:
                out.append((self.u(a), self.u(b)))
        return tuple(out)


# -- public functions -----------------------------------------------------------------------------
def equilibrium(
    params: Parameters, u_c: float, *, omega_max: float | None = None
) -> tuple[Equilibrium, ...]:
    """Isolated equilibria of eq. (1) for ``u = u_c`` and their local stability.

    ``omega_eq`` solves the first eq. of (6),
    ``k_m u_c - T_cu(omega_eq) - T_cl(omega_eq) = 0`` with ``omega_eq > 0``; ``alpha_eq`` is the
    second eq. of (6). Each equilibrium carries the Jacobian of (1) (:func:`jacobian`, including
    ``c_theta``), its eigenvalues, stability by eigenvalues and by criterion (10)-(11). The
    criterion is derived for ``c_theta = 0`` and may disagree with the eigenvalues otherwise.

    Parameters
    ----------
    params : Parameters
    u_c : float
        Constant voltage [V], ``>= 0``.
    omega_max : float, optional
        Upper end of the velocity scan [rad/s] (module docstring).

    Returns
    -------
    tuple of Equilibrium
        All roots, by ascending ``omega_eq``; empty when there is none (``u_c <= u_E`` under
        the uniqueness condition: the equilibrium set of :func:`equilibrium_set` then holds).
    """
    u = _check_voltage(u_c)
    return _Context(params, omega_max).equilibria(u)


def equilibrium_branch(
    params: Parameters, u_c_grid: ArrayLike, *, omega_max: float | None = None
) -> pd.DataFrame:
    """The isolated equilibria along a voltage grid, for the bifurcation diagram (Fig. 9).

    Returns
    -------
    pandas.DataFrame
        One row per equilibrium (several per ``u_c`` if (6) has several roots, none where
        there is no isolated equilibrium; the equilibrium set at ``omega = 0`` for
        ``u_c <= u_E`` is not listed). Columns: ``u_c`` [V], ``root`` (index of the root at this
        ``u_c``, by ascending velocity), ``omega_eq`` [rad/s], ``alpha_eq`` [rad],
        ``stable_eigen``, ``stable_criterion`` (bool; eq. 10), ``max_real_eigenvalue`` [1/s].
        ``df.attrs["units"]`` maps columns to units.
    """
    ctx = _Context(params, omega_max)
    rows: list[dict[str, Any]] = []
    for u in np.asarray(u_c_grid, dtype=float).ravel():
        for i, eq in enumerate(ctx.equilibria(_check_voltage(u))):
            rows.append(
                {
                    "u_c": eq.u_c,
                    "root": i,
                    "omega_eq": eq.omega_eq,
                    "alpha_eq": eq.alpha_eq,
                    "stable_eigen": eq.stable_eigen,
                    "stable_criterion": eq.stable_criterion,
                    "max_real_eigenvalue": eq.max_real_eigenvalue,
                }
            )
    columns = [
        "u_c",
        "root",
        "omega_eq",
        "alpha_eq",
        "stable_eigen",
        "stable_criterion",
        "max_real_eigenvalue",
    ]
    df = pd.DataFrame(rows, columns=columns)
    df = df.astype(
        {
            "u_c": float,
            "root": int,
            "omega_eq": float,
            "alpha_eq": float,
            "stable_eigen": bool,
            "stable_criterion": bool,
            "max_real_eigenvalue": float,
        }
    )
    df.attrs["units"] = {
        "u_c": "V",
        "root": "-",
        "omega_eq": "rad/s",
        "alpha_eq": "rad",
        "stable_eigen": "-",
        "stable_criterion": "-",
        "max_real_eigenvalue": "1/s",
    }
    return df


def _uniqueness(ctx: _Context) -> Uniqueness:
    d_u = _upper_slope(ctx.params)
    vals = d_u + ctx.dT_grid
    i = int(np.argmin(vals))
    w_best, m_best = float(ctx.grid[i]), float(vals[i])
    if 0 < i < ctx.grid.size - 1:
        res = minimize_scalar(
            lambda w: d_u + ctx.slope(w),
            bounds=(float(ctx.grid[i - 1]), float(ctx.grid[i + 1])),
            method="bounded",
            options={"xatol": 1e-12 * float(ctx.grid[i])},
        )
        if res.success and float(res.fun) < m_best:
            w_best, m_best = float(res.x), float(res.fun)
    return Uniqueness(holds=bool(m_best >= 0.0), margin=m_best, omega_worst=w_best)


def uniqueness(params: Parameters, *, omega_max: float | None = None) -> Uniqueness:
    """Uniqueness of the isolated equilibrium per ``u_c`` (condition after eq. 7).

    ``-b_u - Delta b_u - dT_cl/domega <= 0`` for all ``omega > 0`` makes ``T_cu + T_cl``
    non-decreasing, so the first eq. of (6) has at most one root. Returns the worst-case
    margin ``min_omega (b_u + Delta b_u + dT_cl/domega)`` [N m s/rad] and where it occurs.
    """
    return _uniqueness(_Context(params, omega_max))


def classify_friction(params: Parameters, *, omega_max: float | None = None) -> str:
    """Friction type of ``T_cl`` per the paper: ``"6"``, ``"7a"``, ``"7c"``, ``"8a"`` or
    ``"unclassified"`` (see :data:`FRICTION_TYPES` and the module docstring)."""
    return compute_thresholds(params, omega_max=omega_max).friction_type


def _absent(unit: str, description: str, reason: str) -> Quantity:
    return Quantity(None, unit, description, reason)


def compute_thresholds(params: Parameters, *, omega_max: float | None = None) -> Thresholds:
    """All thresholds of Section 4.1 and Appendix A for ``params`` (positive ``u_c``).

    Parameters
    ----------
    params : Parameters
        The parameter set (e.g. :data:`stickslip.model.NOMINAL`, Table 1).
    omega_max : float, optional
        Upper end of the velocity scan [rad/s] (module docstring).

    Returns
    -------
    Thresholds
        ``u_E`` (eq. 7); ``omega_1, omega_2`` (eq. 18) and ``u_1, u_2`` (eq. 20);
        ``omega_h1, omega_h2`` and ``u_h1, u_h2`` (eq. 16); ``omega_g1, omega_g2`` and
        ``u_g1, u_g2`` (eq. 17); ``d_1..d_3, d_min`` (eq. 11); the friction type (Figs. 6-8);
        uniqueness (after eq. 7); the stability intervals (Figs. 6-8, Appendix A).
    """
    ctx = _Context(params, omega_max)
    km = params.k_m
    uE = ctx.S0 / km
    notes: list[str] = []

    # friction type from the sign pattern of dT_cl/domega
    dT_signed = _denoise(ctx.dT_grid, ctx.noise)
    runs = _sign_runs(dT_signed)
    zero_x = _crossings(ctx.slope, ctx.grid, dT_signed)
    downs = [r for r, d in zero_x if d < 0]
    w1 = downs[0] if runs[:1] == (1,) and downs else None
    ups = [r for r, d in zero_x if d > 0 and (w1 is None or r > w1)]
    w2 = ups[0] if ups and (w1 is not None or runs[:1] == (-1,)) else None
    if runs in ((), (1,)):
        ftype = "6"
    elif runs == (1, -1, 1):
        assert w2 is not None
        ftype = "7a" if ctx.T(w2) > ctx.T0 else "7c"
    elif runs in ((-1, 1), (-1,)):
        ftype = "8a"
    else:
        ftype = "unclassified"
        notes.append(
            f"dT_cl/domega has the sign pattern {runs} on the scan, which matches none of "
            "Figs. 6-8: only the first negative-damping range is analysed and the per-type "
            "intervals (GAS, equilibrium set) are left empty"
        )

    # omega_1, omega_2 (eq. 18)
    desc_w1 = "start of the negative-damping range, dT_cl/domega = 0 (eq. 18), Fig. 18"
    desc_w2 = "end of the negative-damping range, dT_cl/domega = 0 (eq. 18), Fig. 18"
    if ftype == "6":
        r = "dT_cl/domega >= 0 for all omega > 0 (no negative damping, Fig. 6 type): eq. (18) "
        r += "has no root"
        q_w1 = _absent("rad/s", desc_w1, r)
        q_w2 = _absent("rad/s", desc_w2, r)
    else:
        if w1 is not None:
            q_w1 = Quantity(w1, "rad/s", desc_w1)
        else:
            q_w1 = _absent(
                "rad/s",
                desc_w1,
                "dT_cl/domega < 0 already at omega -> 0+ (slope "
                f"{ctx.dT_grid[0]:.6g} N m s/rad at omega = {ctx.lo:.3g} rad/s; negative damping "
                "from 0+, Fig. 8a type): T_cl has no local maximum at omega > 0",
            )
        if w2 is not None:
            q_w2 = Quantity(w2, "rad/s", desc_w2)
        else:
            q_w2 = _absent(
                "rad/s",
                desc_w2,
                "dT_cl/domega does not become positive again up to omega_hi = "
                f"{ctx.hi:.6g} rad/s (no positive damping at high velocity, e.g. b_l = 0): the "
                "negative-damping range does not end",
            )

    # extrema of T_cl
    desc_tmax = "T_cl(omega_1), local maximum of the lower friction curve"
    desc_tmin = "T_cl(omega_2), min of T_cl over the negative-damping range (Figs. 7a/7c)"
    q_tmax = (
        Quantity(ctx.T(w1), "N m", desc_tmax)
        if w1 is not None
        else _absent("N m", desc_tmax, f"omega_1 absent: {q_w1.absent_reason}")
    )
    q_tmin = (
        Quantity(ctx.T(w2), "N m", desc_tmin)
        if w2 is not None
        else _absent("N m", desc_tmin, f"omega_2 absent: {q_w2.absent_reason}")
    )

    # d_1..d_min (eq. 11)
    dmp = ctx.damping
    unit_d = "N m s/rad"
    q_d1 = Quantity(dmp.d_1, unit_d, "d_1 = -(b_u + Delta b_u) J_A / J_u, eq. (11)")
    q_d2 = Quantity(dmp.d_2, unit_d, "d_2 = -(b_u + Delta b_u), eq. (11)")
    desc_d3 = "d_3, larger root of the Hurwitz condition a_2 a_1 = a_0, eq. (11)"
    q_d3 = (
        Quantity(dmp.d_3, unit_d, desc_d3)
        if dmp.d_3 is not None
        else _absent(unit_d, desc_d3, str(dmp.d_3_absent_reason))
    )
    q_dmin = Quantity(
        dmp.d_min,
        unit_d,
        "d_min = max(d_1, d_2, d_3): isolated equilibria are locally asymptotically stable iff "
        "dT_cl/domega(omega_eq) > d_min, eq. (10) (derived for c_theta = 0)",
    )

    # Hopf points (eq. 16)
    g_grid = _denoise(ctx.dT_grid - dmp.d_min, ctx.noise)
    h_x = _crossings(lambda w: ctx.slope(w) - dmp.d_min, ctx.grid, g_grid)
    h_runs = _sign_runs(g_grid)
    downs_h = [r for r, d in h_x if d < 0]
    wh1 = downs_h[0] if h_runs[:1] == (1,) and downs_h else None
    ups_h = [r for r, d in h_x if d > 0 and (wh1 is None or r > wh1)]
    wh2 = ups_h[0] if ups_h and (wh1 is not None or h_runs[:1] == (-1,)) else None
    desc_h1 = "first Hopf point: dT_cl/domega falls through d_min (eqs. 10, 16)"
    desc_h2 = "second Hopf point: dT_cl/domega rises through d_min (eqs. 10, 16)"
    if h_runs in ((), (1,)):
        r = (
            f"dT_cl/domega > d_min = {dmp.d_min:.6g} N m s/rad for all omega > 0: criterion (10) "
            "holds on the whole branch, no Hopf point"
        )
        q_wh1 = _absent("rad/s", desc_h1, r)
        q_wh2 = _absent("rad/s", desc_h2, r)
    else:
        q_wh1 = (
            Quantity(wh1, "rad/s", desc_h1)
            if wh1 is not None
            else _absent(
                "rad/s",
                desc_h1,
                f"dT_cl/domega < d_min = {dmp.d_min:.6g} N m s/rad already at omega -> 0+: the "
                "isolated equilibria are unstable from u_E on",
            )
        )
        q_wh2 = (
            Quantity(wh2, "rad/s", desc_h2)
            if wh2 is not None
            else _absent(
                "rad/s",
                desc_h2,
                f"dT_cl/domega does not rise above d_min = {dmp.d_min:.6g} N m s/rad again up to "
                f"omega_hi = {ctx.hi:.6g} rad/s (no positive damping at high velocity)",
            )
        )

    # omega_g1, omega_g2 (eq. 17)
    desc_g1 = "T_cl(omega_g1) = T_cl(omega_2), omega_g1 < omega_1 (eq. 17, Fig. 18)"
    desc_g2 = "T_cl(omega_g2) = T_cl(omega_1), omega_g2 > omega_2 (eq. 17, Fig. 18)"
    if ftype == "6":
        r = "no negative damping (Fig. 6 type): the sector condition (15) holds for every "
        r += "equilibrium, eq. (17) is not needed"
        q_wg1 = _absent("rad/s", desc_g1, r)
        q_wg2 = _absent("rad/s", desc_g2, r)
    else:
        if w1 is None:
            q_wg1 = _absent(
                "rad/s",
                desc_g1,
                "omega_1 absent (negative damping from 0+, Fig. 8a type): there is no rising "
                "part (0, omega_1) on which T_cl(omega) = T_cl(omega_2) could hold",
            )
        elif w2 is None:
            q_wg1 = _absent("rad/s", desc_g1, f"omega_2 absent: {q_w2.absent_reason}")
        else:
            level = ctx.T(w2)
            if level <= ctx.T0:
                q_wg1 = _absent(
                    "rad/s",
                    desc_g1,
                    f"min T_cl over the negative-damping range, T_cl(omega_2) = {level:.6g} N m, "
                    f"is not above the static level T_sl = T_cl(0+) = {ctx.T0:.6g} N m "
                    "(min T_cl < T_sl, Fig. 7c type): T_cl > T_cl(omega_2) on (0, omega_1), so "
                    "eq. (17) has no solution omega_g1 < omega_1",
                )
            else:

                def f_g1(w: float) -> float:
                    return (ctx.T0 if w == 0.0 else ctx.T(w)) - level

                q_wg1 = Quantity(_brentq(f_g1, 0.0, w1), "rad/s", desc_g1)
        if w2 is None:
            q_wg2 = _absent("rad/s", desc_g2, f"omega_2 absent: {q_w2.absent_reason}")
        else:
            level2 = ctx.T(w1) if w1 is not None else ctx.T0
            if w1 is None:
                desc_g2 = (
                    "T_cl(omega_g2) = T_cl(0+) = T_sl, omega_g2 > omega_2 (eq. 17 with the "
                    "static level replacing T_cl(omega_1), Fig. 8a type)"
                )
            root = _first_root_above(lambda w: ctx.T(w) - level2, w2, ctx.grid, ctx.T_grid - level2)
            q_wg2 = (
                Quantity(root, "rad/s", desc_g2)
                if root is not None
                else _absent(
                    "rad/s",
                    desc_g2,
                    f"T_cl stays below T_cl(omega_1) = {level2:.6g} N m for all omega > omega_2",
                )
            )

    def volt(q: Quantity, name: str, desc: str) -> Quantity:
        if q.value is None:
            return _absent("V", desc, f"{name} absent: {q.absent_reason}")
        return Quantity(ctx.u(q.value), "V", desc)

    q_u1 = volt(q_w1, "omega_1", "u_1 = u(omega_1) = (T_cu + T_cl)(omega_1) / k_m, eq. (20)")
    q_u2 = volt(q_w2, "omega_2", "u_2 = u(omega_2), eq. (20)")
    q_uh1 = volt(q_wh1, "omega_h1", "u_h1 = u(omega_h1), first Hopf bifurcation, eq. (16)")
    q_uh2 = volt(q_wh2, "omega_h2", "u_h2 = u(omega_h2), second Hopf bifurcation, eq. (16)")
    q_ug1 = volt(q_wg1, "omega_g1", "u_g1 = u(omega_g1), eq. (17)")
    q_ug2 = volt(
        q_wg2,
        "omega_g2",
        "u_g2 = u(omega_g2), eq. (17): isolated equilibria are globally asymptotically stable "
        "beyond it",
    )
    q_uE = Quantity(
        uE,
        "V",
        "u_E = (T_su + Delta T_su + T_sl) / k_m, eq. (7): equilibrium set for u_c <= u_E, "
        "isolated equilibria above",
    )

    # uniqueness
    uniq = _uniqueness(ctx)
    if not uniq.holds:
        notes.append(
            "the uniqueness condition after eq. (7) fails (margin "
            f"{uniq.margin:.6g} N m s/rad at omega = {uniq.omega_worst:.6g} rad/s): eq. (6) may "
            "have several roots and the voltage intervals, computed as images of velocity "
            "intervals under u(omega), may overlap"
        )
    if params.c_theta != 0.0:
        notes.append(
            f"c_theta = {params.c_theta} N m s/rad != 0: eq. (11), the Hopf points (16) and the "
            "criterion intervals are derived for c_theta = 0; use the eigenvalues of "
            "equilibrium()/equilibrium_branch() instead"
        )
    # intervals
    i_min = int(np.argmin(ctx.S_grid))
    S_inf = min(ctx.S0, float(ctx.S_grid[i_min]))
    if S_inf < ctx.S0 and 0 < i_min < ctx.grid.size - 1:
        res = minimize_scalar(
            ctx.S,
            bounds=(float(ctx.grid[i_min - 1]), float(ctx.grid[i_min + 1])),
            method="bounded",
        )
        S_inf = min(S_inf, float(res.fun))
    las_iso = ctx.segments(g_grid, h_x)
    sector = ctx.segments(dT_signed, zero_x)
    set_exists: Intervals = ((0.0, uE),)
    iso_exist: Intervals = ((S_inf / km, INF),)
    if ftype == "6":
        gas: Intervals = ((0.0, INF),)
        gas_iso: Intervals = ((uE, INF),)
        gas_set, las_set = set_exists, set_exists
    elif ftype == "7a":
        assert q_ug1.value is not None and q_ug2.value is not None
        gas = ((0.0, q_ug1.value), (q_ug2.value, INF))
        gas_iso = ((uE, q_ug1.value), (q_ug2.value, INF))
        gas_set, las_set = set_exists, set_exists
    elif ftype in ("7c", "8a"):
        gas = ((q_ug2.value, INF),) if q_ug2.value is not None else ()
        gas_iso = gas
        gas_set = ()
        las_set = set_exists if ftype == "7c" else ()
    else:
        gas, gas_iso, gas_set, las_set = (), (), (), ()
    lyap_set = set_exists if ftype != "unclassified" else ()
    intervals = StabilityIntervals(
        equilibrium_set_exists=set_exists,
        isolated_equilibria_exist=iso_exist,
        gas=gas,
        gas_isolated=gas_iso,
        gas_equilibrium_set=gas_set,
        las_equilibrium_set=las_set,
        lyapunov_stable_equilibrium_set=lyap_set,
        las_isolated=las_iso,
        sector_local_isolated=sector,
    )

    return Thresholds(
        params=params,
        friction_type=ftype,
        friction_type_description=FRICTION_TYPES[ftype],
        u_E=q_uE,
        omega_1=q_w1,
        omega_2=q_w2,
        u_1=q_u1,
        u_2=q_u2,
        T_cl_omega_1=q_tmax,
        T_cl_omega_2=q_tmin,
        omega_h1=q_wh1,
        omega_h2=q_wh2,
        u_h1=q_uh1,
        u_h2=q_uh2,
        omega_g1=q_wg1,
        omega_g2=q_wg2,
        u_g1=q_ug1,
        u_g2=q_ug2,
        d_1=q_d1,
        d_2=q_d2,
        d_3=q_d3,
        d_min=q_dmin,
        uniqueness=uniq,
        intervals=intervals,
        omega_scan=(ctx.lo, ctx.hi),
        notes=tuple(notes),
    )
