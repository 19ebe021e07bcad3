"""The equilibria of eq. (1) for a constant voltage ``u_c`` (Section 4.1.1).

- :func:`u_E` (eq. 7) and :func:`voltage_at`, ``u(omega) = (T_cu + T_cl)(omega) / k_m``, the
  voltage at which ``omega`` is the equilibrium velocity (first eq. of 6);
- :class:`EquilibriumSet`, :func:`equilibrium_set` -- the equilibrium set (8) with the bounds
  (9), for ``0 <= u_c <= u_E``;
- :class:`Equilibrium`, :func:`equilibrium`, :func:`equilibrium_branch` -- the isolated
  equilibria (6), each with its linearisation, eigenvalues and criterion (10)
  (:mod:`~stickslip.thresholds.stability`);
- :class:`Uniqueness`, :func:`uniqueness` -- the condition after eq. (7) that makes the root
  of (6) unique per ``u_c``; :func:`min_friction_sum`, the lowest ``T_cu + T_cl``, above which
  isolated equilibria exist.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.optimize import minimize_scalar

from ..model import ArrayLike, FloatArray, Parameters
from .scan import MAX_DOUBLINGS, VelocityScan, crossings, refine_root, upper_slope
from .stability import damping_thresholds, jacobian


@dataclass(frozen=True, slots=True)
class EquilibriumSet:
    """The equilibrium set (8): ``omega_u = omega_l = 0``, ``alpha in [alpha_min, alpha_max]``.

    ``u_c`` [V]; ``alpha_min``, ``alpha_max`` [rad] (eq. 9).
    """

    u_c: float
    alpha_min: float
    alpha_max: float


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


#: Columns of :func:`equilibrium_branch`, in order, with their dtype and unit.
EQUILIBRIUM_BRANCH_COLUMNS: dict[str, tuple[type, str]] = {
    "u_c": (float, "V"),
    "root": (int, "-"),
    "omega_eq": (float, "rad/s"),
    "alpha_eq": (float, "rad"),
    "stable_eigen": (bool, "-"),
    "stable_criterion": (bool, "-"),
    "max_real_eigenvalue": (float, "1/s"),
}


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


def equilibrium_velocities(scan: VelocityScan, u_c: float) -> list[float]:
    """All roots omega > 0 of the first eq. of (6), ``k_m u_c = T_cu(omega) + T_cl(omega)``,
    ascending [rad/s]."""
    target = scan.params.k_m * u_c

    def F(w: float) -> float:
        return target - (scan.S0 if w == 0.0 else scan.S(w))

    pts = np.concatenate([[0.0], scan.grid])
    vals = np.concatenate([[target - scan.S0], target - scan.S_grid])
    roots = [r for r, _ in crossings(F, pts, vals) if r > 0]
    if vals[-1] > 0:  # the last root lies beyond omega_hi
        a = float(pts[-1])
        for _ in range(MAX_DOUBLINGS):
            b = 2.0 * a
            if F(b) < 0:
                roots.append(refine_root(F, a, b))
                break
            a = b
        else:
            raise ValueError(
                f"no equilibrium velocity below {a:g} rad/s for u_c = {u_c} V: the friction "
                "torques T_cu + T_cl do not grow with velocity"
            )
    return roots


def isolated_equilibrium(
    scan: VelocityScan, d_min: float, u_c: float, omega_eq: float
) -> Equilibrium:
    """The equilibrium (6) at ``omega_eq`` for ``u_c``, its linearisation, eigenvalues and
    criterion (10) against ``d_min`` (eq. 11)."""
    J = jacobian(scan.params, omega_eq)
    eig = np.linalg.eigvals(J)
    max_re = float(np.max(eig.real))
    d_l = scan.slope(omega_eq)
    return Equilibrium(
        u_c=u_c,
        omega_eq=omega_eq,
        alpha_eq=-scan.T(omega_eq) / scan.params.k_theta,
        d_l=d_l,
        jacobian=J,
        eigenvalues=eig,
        max_real_eigenvalue=max_re,
        stable_eigen=bool(max_re < 0.0),
        stable_criterion=bool(d_l > d_min),
    )


def _equilibria(scan: VelocityScan, d_min: float, u_c: float) -> tuple[Equilibrium, ...]:
    velocities = equilibrium_velocities(scan, u_c)
    return tuple(isolated_equilibrium(scan, d_min, u_c, w) for w in velocities)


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
        Upper end of the velocity scan [rad/s] (:mod:`stickslip.thresholds`).

    Returns
    -------
    tuple of Equilibrium
        All roots, by ascending ``omega_eq``; empty when there is none (``u_c <= u_E`` under
        the uniqueness condition: the equilibrium set of :func:`equilibrium_set` then holds).
    """
    u = _check_voltage(u_c)
    scan = VelocityScan(params, omega_max)
    return _equilibria(scan, damping_thresholds(params).d_min, u)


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
    scan = VelocityScan(params, omega_max)
    d_min = damping_thresholds(params).d_min
    rows: list[dict[str, Any]] = []
    for u in np.asarray(u_c_grid, dtype=float).ravel():
        for i, eq in enumerate(_equilibria(scan, d_min, _check_voltage(u))):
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
    df = pd.DataFrame(rows, columns=list(EQUILIBRIUM_BRANCH_COLUMNS))
    df = df.astype({key: dtype for key, (dtype, _) in EQUILIBRIUM_BRANCH_COLUMNS.items()})
    df.attrs["units"] = {key: unit for key, (_, unit) in EQUILIBRIUM_BRANCH_COLUMNS.items()}
    return df


def uniqueness_of(scan: VelocityScan) -> Uniqueness:
    """:func:`uniqueness` on the grid of ``scan`` (grid minimum refined by a bounded scalar
    minimisation)."""
    d_u = upper_slope(scan.params)
    vals = d_u + scan.dT_grid
    i = int(np.argmin(vals))
    w_best, m_best = float(scan.grid[i]), float(vals[i])
    if 0 < i < scan.grid.size - 1:
        res = minimize_scalar(
            lambda w: d_u + scan.slope(w),
            bounds=(float(scan.grid[i - 1]), float(scan.grid[i + 1])),
            method="bounded",
            options={"xatol": 1e-12 * float(scan.grid[i])},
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
    return uniqueness_of(VelocityScan(params, omega_max))


def min_friction_sum(scan: VelocityScan) -> float:
    """``inf over omega >= 0 of T_cu(omega) + T_cl(omega)`` [N m] (``0+`` included): isolated
    equilibria exist for ``k_m u_c`` at or above it."""
    i_min = int(np.argmin(scan.S_grid))
    S_inf = min(scan.S0, float(scan.S_grid[i_min]))
    if S_inf < scan.S0 and 0 < i_min < scan.grid.size - 1:
        res = minimize_scalar(
            scan.S,
            bounds=(float(scan.grid[i_min - 1]), float(scan.grid[i_min + 1])),
            method="bounded",
        )
        S_inf = min(S_inf, float(res.fun))
    return S_inf
