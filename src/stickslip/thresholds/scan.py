"""The velocity scan of the lower friction curve: slopes, grid, roots (Section 4.1).

Every velocity threshold of Section 4.1 is a root on ``omega in (0, inf)`` of a function of
``T_cl(omega)``, ``dT_cl/domega`` or ``T_cu + T_cl``. This module holds how they are found (the
choices are in the docstring of :mod:`stickslip.thresholds`):

- the slopes of the friction laws: the law's ``dT_c`` or finite differences that stay at
  ``omega > 0`` (:func:`slope_function`), their rounding-noise level, and the constant slope
  ``b_u + Delta b_u`` of the upper law (eq. 3, :func:`upper_slope`);
- the scanned range ``[omega_lo, omega_hi]`` and the grid on it (:func:`velocity_range`,
  :func:`velocity_grid`);
- roots on the grid: sign runs, sign changes refined by brentq, the first root above a
  velocity with brackets extended by doubling;
- :class:`VelocityScan`: the grid and the curves on it for one parameter set, shared by the
  equilibria, the Hopf points, the bounds of global stability and the intervals.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

from ..model import ArrayLike, FloatArray, FrictionLaw, Parameters
from .quantities import INF, Intervals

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

_FD_CENTRAL = float(np.finfo(float).eps ** 0.2)
_FD_FORWARD = float(np.finfo(float).eps ** (1.0 / 3.0))
_EPS = float(np.finfo(float).eps)


# -- slopes of the friction laws ------------------------------------------------------------------
def _fd_steps(law: FrictionLaw, w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Step sizes and a central-stencil mask for the numerical slope."""
    scale = velocity_range(law, None)[0]
    h = _FD_CENTRAL * np.maximum(w, 0.1 * scale)
    central = w > 4.0 * h
    h = np.where(central, h, _FD_FORWARD * np.maximum(w, 0.1 * scale))
    return h, central


def numerical_slope(law: FrictionLaw, omega: ArrayLike) -> FloatArray:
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


def numerical_slope_noise(law: FrictionLaw, omega: ArrayLike) -> FloatArray:
    """Rounding-noise level of :func:`numerical_slope` (slopes below it count as 0)."""
    w = np.asarray(omega, dtype=float)
    h, _ = _fd_steps(law, w)
    return 20.0 * _EPS * np.abs(np.asarray(law.T_c(w + 2 * h), dtype=float)) / h


def has_analytic_slope(law: FrictionLaw) -> bool:
    """Whether ``law`` has a ``dT_c`` that does not raise ``NotImplementedError``."""
    analytic = getattr(law, "dT_c", None)
    if analytic is None:
        return False
    try:
        analytic(np.array([1.0]))
    except NotImplementedError:
        return False
    return True


def slope_function(law: FrictionLaw) -> Callable[[ArrayLike], FloatArray]:
    """``dT_c/domega`` for omega > 0: the law's ``dT_c`` or a numerical derivative."""
    if has_analytic_slope(law):
        return lambda w: np.asarray(law.dT_c(w), dtype=float)
    return lambda w: numerical_slope(law, w)


def upper_slope(params: Parameters) -> float:
    """The constant slope ``b_u + Delta b_u`` of ``T_cu`` for omega > 0 (eq. 3) [N m s/rad].

    Raises
    ------
    ValueError
        If the upper law's slope varies with omega (eq. 11 assumes it does not).
    """
    slope = slope_function(params.upper_friction)(np.geomspace(1e-3, 1e3, 7))
    ref = float(slope[0])
    if np.ptp(slope) > 1e-9 * max(abs(ref), 1e-300):
        raise ValueError(
            "eq. (11) and the thresholds assume an upper friction linear in omega for omega > 0 "
            "(eq. 3); the upper law's slope varies with omega"
        )
    return ref


def denoise(values: FloatArray, noise: FloatArray | None) -> FloatArray:
    """``values`` with those within the rounding ``noise`` set to 0 (``noise`` None: as is)."""
    if noise is None:
        return values
    return np.where(np.abs(values) <= noise, 0.0, values)


# -- the scanned range and its grid ---------------------------------------------------------------
def velocity_range(law: FrictionLaw, omega_max: float | None) -> tuple[float, float, float]:
    """``(omega_s, omega_lo, omega_hi)`` of the scan [rad/s] (:mod:`stickslip.thresholds`)."""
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


def velocity_grid(scale: float, lo: float, hi: float) -> FloatArray:
    """The union of a logarithmic grid on ``[lo, hi]`` (:data:`POINTS_PER_DECADE`) and a linear
    one on ``(0, min(hi, 50 scale)]`` (:data:`LINEAR_POINTS`) [rad/s]."""
    n_log = int(math.ceil(math.log10(hi / lo) * POINTS_PER_DECADE)) + 1
    log_part = np.geomspace(lo, hi, n_log)
    lin_part = np.linspace(0.0, min(hi, 50.0 * scale), LINEAR_POINTS + 1)[1:]
    grid = np.unique(np.concatenate([log_part, lin_part]))
    return grid[(grid >= lo) & (grid <= hi)]


# -- roots on the grid ----------------------------------------------------------------------------
def refine_root(f: Callable[[float], float], a: float, b: float) -> float:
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


def sign_runs(values: FloatArray) -> tuple[int, ...]:
    """The sequence of signs (+1, -1) of ``values``, zeros dropped and repeats merged."""
    s = np.sign(values)
    s = s[s != 0]
    if s.size == 0:
        return ()
    keep = np.concatenate([[True], s[1:] != s[:-1]])
    return tuple(int(v) for v in s[keep])


def crossings(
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
            root = refine_root(f, float(grid[i]), float(grid[j]))
        else:  # exact zeros between two nonzero values
            root = 0.5 * float(grid[i + 1] + grid[j - 1])
        out.append((root, int(s[j])))
    return out


def first_root_above(
    f: Callable[[float], float], start: float, grid: FloatArray, values: FloatArray
) -> float | None:
    """First root of ``f`` above ``start`` where ``f`` goes from < 0 to >= 0; brackets beyond
    the grid are extended by doubling. ``values = f(grid)``; ``f(start) < 0`` is required."""
    idx = np.flatnonzero((grid > start) & (values >= 0))
    if idx.size:
        j = int(idx[0])
        a = max(start, float(grid[j - 1])) if j > 0 else start
        return refine_root(f, a, float(grid[j])) if values[j] > 0 else float(grid[j])
    a = float(grid[-1])
    for _ in range(MAX_DOUBLINGS):
        b = 2.0 * a
        if f(b) >= 0:
            return refine_root(f, a, b)
        a = b
    return None


def first_crossings(
    runs: tuple[int, ...], found: list[tuple[float, int]]
) -> tuple[float | None, float | None]:
    """The first fall through 0 and the first rise after it, from a function's sign ``runs``
    and its ``found`` crossings (:func:`crossings`).

    The fall counts only if the function starts positive; the rise only after the fall, or
    from ``0+`` if the function starts negative. Used for ``omega_1, omega_2`` (eq. 18: the
    slope ``dT_cl/domega``) and ``omega_h1, omega_h2`` (eq. 16: the slope minus ``d_min``).
    """
    downs = [r for r, d in found if d < 0]
    fall = downs[0] if runs[:1] == (1,) and downs else None
    ups = [r for r, d in found if d > 0 and (fall is None or r > fall)]
    rise = ups[0] if ups and (fall is not None or runs[:1] == (-1,)) else None
    return fall, rise


# -- the scan of one parameter set ----------------------------------------------------------------
class VelocityScan:
    """The velocity grid and the friction curves on it, for one parameter set.

    Attributes
    ----------
    params : Parameters
    upper, lower : FrictionLaw
        ``T_fu`` (eq. 3) and ``T_fl`` (eq. 4).
    scale, lo, hi : float
        ``omega_s``, ``omega_lo`` (stands for ``0+``) and ``omega_hi`` [rad/s].
    grid : ndarray
        The scanned velocities [rad/s] (:func:`velocity_grid`).
    dT : callable
        ``dT_cl/domega`` (:func:`slope_function`).
    T_grid, dT_grid, S_grid : ndarray
        ``T_cl``, ``dT_cl/domega`` and ``T_cu + T_cl`` on ``grid`` [N m, N m s/rad, N m].
    noise : ndarray or None
        Rounding-noise level of ``dT_grid`` when it is numerical, else None.
    T0, S0 : float
        ``T_cl(0+) = T_sl`` and ``T_cu(0+) + T_cl(0+) = k_m u_E`` [N m] (``static_limits()``).
    """

    def __init__(self, params: Parameters, omega_max: float | None = None) -> None:
        self.params = params
        self.upper = params.upper_friction
        self.lower = params.lower_friction
        self.scale, self.lo, self.hi = velocity_range(self.lower, omega_max)
        self.grid = velocity_grid(self.scale, self.lo, self.hi)
        self.dT = slope_function(self.lower)
        self.T_grid = np.asarray(self.lower.T_c(self.grid), dtype=float)
        self.dT_grid = self.dT(self.grid)
        self.noise = (
            None
            if has_analytic_slope(self.lower)
            else numerical_slope_noise(self.lower, self.grid)
        )
        self.S_grid = self.T_grid + np.asarray(self.upper.T_c(self.grid), dtype=float)
        _check_finite(self.T_grid, "T_cl")
        _check_finite(self.dT_grid, "dT_cl/domega")
        self.T0 = float(self.lower.static_limits()[1])
        self.S0 = float(self.upper.static_limits()[1]) + self.T0

    def T(self, w: float) -> float:
        """``T_cl(omega)`` [N m]."""
        return float(self.lower.T_c(w))

    def slope(self, w: float) -> float:
        """``dT_cl/domega`` [N m s/rad]."""
        return float(self.dT(w))

    def S(self, w: float) -> float:
        """``T_cu(omega) + T_cl(omega)`` [N m]."""
        return float(self.upper.T_c(w)) + float(self.lower.T_c(w))

    def u(self, w: float) -> float:
        """``u(omega)`` [V] with ``u(0) = u_E`` and ``u(inf) = inf``."""
        if w == 0.0:
            return self.S0 / self.params.k_m
        if math.isinf(w):
            return INF
        return self.S(w) / self.params.k_m

    def segments(self, values: FloatArray, found: list[tuple[float, int]]) -> Intervals:
        """Voltage images of the velocity intervals where ``values > 0`` (``found``: their
        crossings, :func:`crossings`)."""
        runs = sign_runs(values)
        if not runs:
            return ()
        edges = [0.0] + [r for r, _ in found] + [INF]
        if len(edges) != len(runs) + 1:  # pragma: no cover - consistent by construction
            raise RuntimeError("sign runs and crossings disagree")
        out = []
        for sign, a, b in zip(runs, edges[:-1], edges[1:], strict=True):
            if sign > 0:
                out.append((self.u(a), self.u(b)))
        return tuple(out)
