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

Modules, in the order :func:`compute_thresholds` uses them:

- :mod:`~stickslip.thresholds.quantities` -- :class:`Quantity` (a threshold with its unit, or
  absent with a reason), the interval types, numbers as JSON;
- :mod:`~stickslip.thresholds.scan` -- the velocity scan: the laws' slopes (analytic or by
  finite differences), the range and grid, roots on it, :class:`~.scan.VelocityScan`;
- :mod:`~stickslip.thresholds.stability` -- the linearisation (:func:`jacobian`) and
  criterion (10)-(11) (:func:`damping_thresholds`, the Routh-Hurwitz condition);
- :mod:`~stickslip.thresholds.equilibria` -- :func:`u_E`, :func:`voltage_at`, the equilibrium
  set (:func:`equilibrium_set`), the isolated equilibria (:func:`equilibrium`,
  :func:`equilibrium_branch`), :func:`uniqueness`;
- :mod:`~stickslip.thresholds.negative_damping` -- the friction type (:data:`FRICTION_TYPES`)
  and the negative-damping range ``omega_1, omega_2`` (eq. 18);
- :mod:`~stickslip.thresholds.hopf` -- the Hopf points ``omega_h1, omega_h2`` (eq. 16);
- :mod:`~stickslip.thresholds.global_stability` -- ``omega_g1, omega_g2`` (eq. 17), beyond
  which the equilibria are globally asymptotically stable (``u_g2``: the estimate of the fold E);
- :mod:`~stickslip.thresholds.intervals` -- the voltage intervals of existence and stability
  (:class:`StabilityIntervals`);
- :mod:`~stickslip.thresholds.result` -- :class:`Thresholds` and its JSON form
  (``thresholds.json``);
- :mod:`~stickslip.thresholds.compute` -- :func:`compute_thresholds`, :func:`classify_friction`.

Nothing here draws: the report's section :mod:`stickslip.report.model` shows the thresholds
from ``thresholds.json``.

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

from .compute import classify_friction, compute_thresholds
from .equilibria import (
    Equilibrium,
    EquilibriumSet,
    Uniqueness,
    equilibrium,
    equilibrium_branch,
    equilibrium_set,
    u_E,
    uniqueness,
    voltage_at,
)
from .intervals import INTERVAL_DESCRIPTIONS, StabilityIntervals
from .negative_damping import FRICTION_TYPES
from .quantities import Quantity
from .result import Thresholds
from .stability import DampingThresholds, damping_thresholds, jacobian

__all__ = [
    "FRICTION_TYPES", "INTERVAL_DESCRIPTIONS", "DampingThresholds", "Equilibrium",
    "EquilibriumSet", "Quantity", "StabilityIntervals", "Thresholds", "Uniqueness",
    "classify_friction", "compute_thresholds", "damping_thresholds", "equilibrium",
    "equilibrium_branch", "equilibrium_set", "jacobian", "u_E", "uniqueness", "voltage_at",
]
