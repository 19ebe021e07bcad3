"""Numerical bifurcation analysis of model (1)-(4) in the constant input voltage ``u_c``
(Sections 4.2 and 4.3 of Mihajlovic et al. 2006, Figs. 9-11): equilibria, periodic orbits by
shooting and pseudo-arclength path following through the non-smooth bifurcations, Floquet
multipliers, the labelled points A-E.

The bifurcation diagram (Fig. 9)
--------------------------------
- ``e1``: the equilibrium set (8)-(9) for ``u_c <= u_E``; it shrinks to a point at **A**
  (``u_c = u_E``, eq. 7), where the branch of isolated equilibria (6) starts.
- ``e2, e3, e4``: the isolated equilibria, split where their stability (eigenvalues of the
  linearisation, :func:`stickslip.thresholds.jacobian`) changes: at the Hopf points **B** and
  **C**, found here as the zeros of the largest real part of the eigenvalues (independently of
  the criterion (10)-(11) that gives ``u_h1, u_h2`` in :mod:`stickslip.thresholds`).
- ``p1, p2, ...``: branches of periodic orbits, each of one kind: *slip* orbits (the lower disc
  never stops, born at a Hopf point) or *stick-slip* orbits (a stick phase per period). They
  meet at **grazing** orbits, which touch ``omega_l = 0`` with zero stick time. **D** and **E**
  are the lowest and the highest turning point in ``u_c`` of the periodic branches; in the
  nominal case they are *discontinuous fold bifurcations*: the branch turns at the grazing
  orbit, where the Floquet multipliers jump across the unit circle instead of passing through
  +1 (Leine et al., ref. [29] of the paper).

Method
------
**Sections.** Every orbit is represented by one point of the surface ``Sigma`` where
``omega_l`` has a local minimum, ``J_A d(omega_l)/dt = T_req,l(x) - T_fl(omega_l) = 0`` with
``omega_l`` slipping forwards, i.e. (``c = c_theta``)::

    alpha = (c (omega_u - m) - T_fl(m)) / k_theta,     omega_l = m >= 0,  omega_u = w,

coordinatised by ``(w, m)``. At ``m = 0`` this is the lower disc's **break-away set**
``T_req,l = T_cl(0+)``: a stick phase ends on it, wherever it began, because during a stick
``omega_l = 0`` and the whole state moves on a known set. So a stick-slip orbit is a fixed point
of the one-dimensional *break-away map* ``w -> P_s(w; u_c)`` (from one forward break-away to the
next, through the slip arc and the stick phase), and a slip orbit a fixed point of the
two-dimensional Poincare map ``(w, m) -> P(w, m; u_c)`` on ``Sigma``. A grazing orbit is a slip
orbit with ``m = 0``: the two families share the point ``(w, 0)``.

**Maps.** Both maps are flows of the exact event-driven simulator
(:func:`stickslip.simulate.flow`): ``P_s`` stops at the next forward break-away (a mode switch
located to machine precision), ``P`` at the next upward crossing of ``Sigma`` (located on the
dense output). ``P`` is evaluated with the lower disc *held* in forward slip (its friction
continued smoothly through ``omega_l = 0``): for orbits with ``min omega_l > 0`` this is the
true flow, and it extends the slip family smoothly to ``m < 0``, so that the grazing orbit is an
ordinary regular solution of ``P(w, 0; u) = (w, 0)`` instead of a corner.

**Path following.** Pseudo-arclength continuation (Keller) of the curves ``P_s(w; u) - w = 0``
in ``(w, u)`` and ``P(w, m; u) - (w, m) = 0`` in ``(w, m, u)``: Euler predictor along the
tangent (the null vector of the Jacobian), chord-Newton corrector on the residual plus the
arclength condition, steps limited so that ``|du_c| <= u_step`` and the change of the maximum of
``omega_l`` stays near ``omega_step`` (the diagram's resolution), and adapted to the corrector's
convergence. Folds in ``u_c`` are passed without special treatment; a smooth fold is then
located by cubic Hermite interpolation of ``u_c`` along the arclength between the two orbits
whose tangents bracket it (error ~ step^4). A branch is started at each
Hopf point (a small orbit from the critical eigenvector, amplitude ``hopf_amplitude *
omega_h``) and at the stick-slip cycles reached by simulations from rest at the ``seeds``
voltages, unless they lie on a branch already found. A slip branch whose ``m`` passes 0 ends
at the grazing orbit (solved for exactly); a stick-slip branch whose stick time tends to 0 ends
there too; the other family is then started from the grazing orbit, into its own side. A slip
branch ends when it returns to a Hopf point, any branch when it leaves ``[u_min, u_max]``.

**Floquet multipliers.** Finite differences on the return maps (forward, relative step
``fd_step``): the map is the exact composition of the smooth flows of the modes *and* the
switching conditions, so its Jacobian equals the monodromy matrix with the saltation matrices
at every mode switch, restricted to the section -- which is what the saltation approach
computes, without deriving and integrating the variational equations of each mode. It is
cheap because the maps are low-dimensional: for a stick-slip orbit the monodromy matrix has the
trivial multiplier 1, the multiplier 0 (the stick phase collapses ``omega_l`` and hence one
direction) and one nontrivial multiplier ``dP_s/dw``; one extra flow gives it. For a slip orbit
the two nontrivial multipliers are the eigenvalues of the 2x2 Jacobian of ``P`` (two extra
flows). The same Jacobians serve the corrector, so the multipliers cost nothing extra. With
the integration tolerance ``rtol`` the differences are accurate to about ``rtol / fd_step``
(1e-5 with the defaults), far below what stability decisions need except exactly at a fold.
The maps are integrated with a step limit (``max_step``) that keeps DOP853 inside its stability
region during long stick phases; without it the maps are noisy at ~1e-7 (see
:mod:`stickslip.simulate`) and their differences meaningless.

**Cost.** The nominal diagram (about 650 orbits at ``u_step = 0.01 V``) takes about 3000 map
evaluations, each one period of the compiled event-driven flow: about a second
(``benchmarks/bench_continuation.py``, which also times a brute-force sweep).

Outputs
-------
:func:`bifurcation_diagram` returns a :class:`Diagram`: ``table`` (the rows of
``continuation.csv``: ``branch, kind, u_c, omega_max, omega_min, omega_eq, period, stable,
max_abs_multiplier, stick_fraction, max_real_eigenvalue, orbit, section_omega_u,
section_omega_l, label``; units in :data:`UNITS` and :data:`EXTRA_UNITS`) and
``points`` (A-E, plus the grazing orbits and every turning point; ``points.json``).
:func:`plot_diagram`, :func:`plot_overlay`, :func:`plot_experiment_overlay` draw Figs. 9-12;
:func:`report_section` is the report's section.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.figure import Figure
from scipy.optimize import brentq

from .model import FrictionLaw, Parameters
from .report.html import Section, details, figure_html, html_table, paragraph
from .report.style import COLORS, new_figure, style
from .report.style import label as axis_label
from .simulate import PoincareSection, State, flow, simulate, stable_max_step
from .thresholds import compute_thresholds, equilibrium_branch, jacobian, voltage_at

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

#: Parameters of the lower disc's friction law (eq. 4) that a friction variant may override.
LOWER_FRICTION_KEYS = ("T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")

#: Columns of ``continuation.csv`` and their units.
UNITS: dict[str, str] = {
    "branch": "-",
    "kind": "-",
    "u_c": "V",
    "omega_max": "rad/s",
    "omega_min": "rad/s",
    "omega_eq": "rad/s",
    "period": "s",
    "stable": "-",
    "max_abs_multiplier": "-",
    "stick_fraction": "-",
    "max_real_eigenvalue": "1/s",
    "label": "-",
}

#: Further columns: the kind of orbit (``slip`` or ``stick-slip``) and the orbit's point on
#: the section Sigma (``omega_u`` and ``omega_l`` there, rad/s: with ``alpha`` from the section's
#: equation a state on the orbit, to restart it from).
EXTRA_UNITS: dict[str, str] = {"orbit": "-", "section_omega_u": "rad/s",
                               "section_omega_l": "rad/s"}
#: Column order of ``continuation.csv``.
COLUMNS = [*(c for c in UNITS if c != "label"), *EXTRA_UNITS, "label"]

KIND_EQUILIBRIUM = "equilibrium"
KIND_EQUILIBRIUM_SET = "equilibrium_set"
KIND_PERIODIC = "periodic"
ORBIT_SLIP = "slip"
ORBIT_STICK_SLIP = "stick-slip"


# ---------------------------------------------------------------------------------------------
# Settings
# ---------------------------------------------------------------------------------------------
#: Keys of the config block ``continuation`` that are not :class:`ContinuationSettings`.
NOT_SETTINGS = ("friction_variants", "amplitude_voltages")

@dataclass(frozen=True, slots=True)
class ContinuationSettings:
    """Range, resolution and tolerances of the continuation (config block ``continuation``).

    Attributes
    ----------
    u_min, u_max : float
        Voltage range of the diagram [V].
    u_step : float
        Resolution: largest ``|du_c|`` between neighbouring points of a branch, and the grid
        step of the equilibrium branches [V].
    omega_step : float
        Resolution in amplitude: a step that changes the maximum of ``omega_l`` by more than
        twice this is shortened [rad/s].
    rtol, atol : float
        Tolerances of the integrations of the return maps.
    newton_tol : float
        Residual of the fixed-point equations at which an orbit is accepted [rad/s].
    max_newton : int
        Corrector iterations per continuation step.
    ds_max : float
        Largest pseudo-arclength step (in the units of ``(w, m)`` [rad/s] and ``u`` [V]).
    ds_min : float
        Smallest step before a branch is given up.
    fd_step : float
        Relative step of the finite differences of the return maps.
    hopf_amplitude : float
        Amplitude of the first orbit of a branch born at a Hopf point, relative to the Hopf
        velocity omega_h [-].
    seeds : tuple of float
        Voltages [V] of simulations from rest whose stick-slip cycles start a branch, unless on
        a branch already found.
    t_return_max : float
        Longest return time of the maps [s]; a longer period ends a branch.
    max_multiplier : float
        A slip branch ends where its largest Floquet multiplier exceeds this: single shooting
        amplifies the integration error by it and its Newton basin shrinks like its inverse
        (multiple shooting would be needed beyond).
    max_step : float or None
        Largest integration step of the maps [s]; ``None``: ``3 / lambda_max``, with
        ``lambda_max`` the largest eigenvalue modulus of the linearised modes (the upper disc's
        viscous mode ``b_u / J_u`` during a stick phase, about 5 1/s nominally). Without it the
        error-controlled DOP853 steps across its stability limit (``|h lambda| ~ 6``) during long
        stick phases, where the fast mode has died out, and its error estimate then misses
        errors of ~1e-7 whatever ``rtol``: the maps become noisy and their derivatives (the
        multipliers) wrong.
    max_points : int
        Most points of one branch.
    """

    u_min: float = 0.0
    u_max: float = 6.0
    u_step: float = 0.01
    omega_step: float = 0.1
    rtol: float = 1e-11
    atol: float = 1e-13
    newton_tol: float = 1e-8
    max_newton: int = 8
    ds_max: float = 0.05
    ds_min: float = 1e-8
    fd_step: float = 1e-6
    hopf_amplitude: float = 0.02
    seeds: tuple[float, ...] = (1.0,)
    t_return_max: float = 600.0
    max_points: int = 5000
    max_multiplier: float = 1000.0
    max_step: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "seeds", tuple(float(x) for x in self.seeds))
        if not self.u_min < self.u_max:
            raise ValueError(f"u_min ({self.u_min} V) must be below u_max ({self.u_max} V)")
        for key in ("u_step", "omega_step", "rtol", "atol", "newton_tol", "ds_max", "ds_min",
                    "fd_step", "hopf_amplitude", "t_return_max", "max_multiplier"):
            if not getattr(self, key) > 0:
                raise ValueError(f"continuation setting {key} must be > 0, got "
                                 f"{getattr(self, key)!r}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None) -> ContinuationSettings:
        """From the config block (unknown keys rejected; the block's other keys,
        :data:`NOT_SETTINGS`, ignored)."""
        data = dict(data or {})
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names - set(NOT_SETTINGS)
        if unknown:
            raise ValueError(f"unknown continuation setting(s) {sorted(unknown)}; expected "
                             f"{sorted(names)}")
        return cls(**{k: v for k, v in data.items() if k in names})

    def to_dict(self) -> dict[str, Any]:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


def friction_variant(base: Parameters, overrides: Mapping[str, float], name: str) -> Parameters:
    """``base`` with its lower-disc friction (eq. 4) changed by ``overrides`` (Section 4.3).

    Only :data:`LOWER_FRICTION_KEYS` may be overridden: the variants of Figs. 10-11 change the
    friction at the lower disc and nothing else.
    """
    bad = set(overrides) - set(LOWER_FRICTION_KEYS)
    if bad:
        raise ValueError(f"friction variant {name!r}: {sorted(bad)} are not lower-friction "
                         f"parameters; allowed: {list(LOWER_FRICTION_KEYS)}")
    return base.replace(**{k: float(v) for k, v in overrides.items()}, name=name)


# ---------------------------------------------------------------------------------------------
# Return maps
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Return:
    """One evaluation of a return map from ``(w, m)`` at ``u``."""

    w: float  # omega_u at the return [rad/s]
    m: float  # omega_l at the return (0 after a break-away) [rad/s]
    period: float  # return time [s]
    stuck: bool  # the return is a forward break-away (a stick phase on the way)
    ok: bool  # a return happened before t_return_max
    stick_time: float  # time the lower disc stuck [s]
    omega_l: tuple[float, float]  # (min, max) on the way
    omega_u: tuple[float, float]


_SECTION = PoincareSection.minimum("omega_l")


class _Maps:
    """The break-away map P_s and the Poincare map P on Sigma (module docstring)."""

    def __init__(self, params: Parameters, settings: ContinuationSettings) -> None:
        self.params = params
        self.s = settings
        self.law = params.lower_friction
        if self.law.n_states:
            raise NotImplementedError("the continuation needs a lower friction law without "
                                      "internal states (its break-away set is then a curve)")
        self.hi = float(self.law.static_limits()[1])
        self.evaluations = 0
        self.max_step = settings.max_step or stable_max_step(params)

    def start(self, w: float, m: float) -> State:
        """The point ``(w, m)`` of Sigma, lower disc slipping forwards."""
        p = self.params
        k, c = p.k_theta, p.c_theta
        if m == 0.0:
            alpha = (c * w - self.hi) / k
            # Make sure the kernel sees T_req >= T_cl(0+): the disc starts slipping, not stuck.
            for _ in range(8):
                if -(k * alpha + c * (0.0 - w)) >= self.hi:
                    break
                alpha = np.nextafter(alpha, -np.inf)
        else:
            alpha = (c * (w - m) - float(self.law.slip_torque(m, 1))) / k
        return State(alpha=float(alpha), omega_u=float(w), omega_l=float(m), mode_l=1)

    def _flow(self, w: float, m: float, u: float, t_skip: float, virtual: bool,
              gate: float) -> _Return:
        """One return: flows on past minima of omega_l above ``gate`` (local minima of the
        slip phase that are not the orbit's lowest point: an orbit of a sharp Stribeck curve
        may wiggle)."""
        self.evaluations += 1
        state, t0, skip = self.start(w, m), 0.0, t_skip
        stick, lo, hi, lo_u, hi_u = 0.0, math.inf, -math.inf, math.inf, -math.inf
        while True:
            r = flow(self.params, u, state, t0=t0, t_end=self.s.t_return_max,
                     stop_switch=None if virtual else ("lower", 0, 1), section=_SECTION,
                     t_skip=skip, hold=("lower",) if virtual else (), rtol=self.s.rtol,
                     atol=self.s.atol, max_step=self.max_step)
            stick += r.stick_time("lower")
            lo, hi = min(lo, r.extrema["omega_l"][0]), max(hi, r.extrema["omega_l"][1])
            lo_u = min(lo_u, r.extrema["omega_u"][0])
            hi_u = max(hi_u, r.extrema["omega_u"][1])
            if r.stopped_by != "section" or r.state.omega_l <= gate:
                break
            state, t0, skip = r.state, r.t, 1e-3 * max(t_skip, 1.0)
        stuck = r.stopped_by == "switch"
        return _Return(
            w=r.state.omega_u, m=0.0 if stuck else r.state.omega_l, period=r.t, stuck=stuck,
            ok=r.success and r.stopped_by != "t_end", stick_time=stick, omega_l=(lo, hi),
            omega_u=(lo_u, hi_u),
        )

    def breakaway(self, w: float, u: float, t_skip: float, gate: float = math.inf
                  ) -> _Return:
        """P_s: from the break-away set to the next forward break-away (or a return to Sigma
        at a minimum of omega_l below ``gate`` without a stick, ``stuck = False``)."""
        return self._flow(w, 0.0, u, t_skip, virtual=False, gate=gate)

    def poincare(self, w: float, m: float, u: float, t_skip: float, gate: float = math.inf
                 ) -> _Return:
        """P with the lower disc held in forward slip (the true flow while omega_l > 0); the
        return is the next minimum of omega_l below ``gate``."""
        return self._flow(w, m, u, t_skip, virtual=True, gate=gate)


def section_state(params: Parameters, omega_u: float, omega_l: float) -> State:
    """The state of ``Sigma`` with ``omega_u`` and ``omega_l >= 0`` (columns ``section_omega_u``,
    ``section_omega_l`` of ``continuation.csv``), lower disc slipping forwards: from it one
    period of the orbit is a flow to the next forward break-away (stick-slip orbits) or the
    next minimum of ``omega_l``."""
    return _Maps(params, ContinuationSettings()).start(float(omega_u), float(omega_l))


# ---------------------------------------------------------------------------------------------
# The two fixed-point systems
# ---------------------------------------------------------------------------------------------
@dataclass(slots=True)
class _Point:
    """A converged orbit of a branch: unknowns ``y``, its return, Jacobian and tangent."""

    y: FloatArray
    ret: _Return
    J: FloatArray
    tangent: FloatArray
    multipliers: tuple[complex, ...]
    grazing: bool = False
    hopf: bool = False  # the end point of a slip branch at a Hopf point (amplitude 0)
    twin: _Point | None = None  # at a grazing orbit: the same orbit as the other family's point


class _StickSlip:
    """``G(w, u) = P_s(w; u) - w = 0``; unknowns ``y = (w, u)``."""

    kind = ORBIT_STICK_SLIP
    dim = 2
    U = 1

    def __init__(self, maps: _Maps) -> None:
        self.maps = maps
        self.gate = math.inf  # returns at minima of omega_l above this are passed by

    def near(self, ret: _Return) -> None:
        """Set the gate from an orbit nearby: only a minimum in the lowest quarter of it
        counts as a return without stick (an arc that just misses omega_l = 0)."""
        self.gate = 0.25 * ret.omega_l[1]

    def residual(self, y: FloatArray, t_skip: float) -> tuple[FloatArray | None, _Return]:
        r = self.maps.breakaway(y[0], y[1], t_skip, self.gate)
        if not (r.ok and r.stuck):
            return None, r
        return np.array([r.w - y[0]]), r

    def jacobian(self, y: FloatArray, F0: FloatArray, t_skip: float) -> FloatArray | None:
        h = self.maps.s.fd_step
        J = np.empty((1, 2))
        for i in range(2):
            d = h * max(1.0, abs(y[i]))
            for sign in (1.0, -1.0):  # forward; backward if the forward point does not stick
                yy = y.copy()
                yy[i] += sign * d
                F, _ = self.residual(yy, t_skip)
                if F is not None:
                    J[:, i] = sign * (F - F0) / d
                    break
            else:
                return None
        return J

    @staticmethod
    def multipliers(J: FloatArray) -> tuple[complex, ...]:
        # Trivial 1 and the 0 of the stick phase left out: the one nontrivial multiplier.
        return (complex(J[0, 0] + 1.0),)


class _Slip:
    """``F(w, m, u) = P(w, m; u) - (w, m) = 0``; unknowns ``y = (w, m, u)``."""

    kind = ORBIT_SLIP
    dim = 3
    U = 2

    def __init__(self, maps: _Maps) -> None:
        self.maps = maps
        self.gate = math.inf

    def near(self, ret: _Return) -> None:
        """Set the gate from an orbit nearby: the return is the next minimum of omega_l in
        its lower half."""
        self.gate = 0.5 * (ret.omega_l[0] + ret.omega_l[1])

    def residual(self, y: FloatArray, t_skip: float) -> tuple[FloatArray | None, _Return]:
        r = self.maps.poincare(y[0], y[1], y[2], t_skip, self.gate)
        if not r.ok:
            return None, r
        return np.array([r.w - y[0], r.m - y[1]]), r

    def jacobian(self, y: FloatArray, F0: FloatArray, t_skip: float) -> FloatArray | None:
        h = self.maps.s.fd_step
        J = np.empty((2, 3))
        for i in range(3):
            d = h * max(1.0, abs(y[i]))
            yy = y.copy()
            yy[i] += d
            F, _ = self.residual(yy, t_skip)
            if F is None:
                return None
            J[:, i] = (F - F0) / d
        return J

    @staticmethod
    def multipliers(J: FloatArray) -> tuple[complex, ...]:
        ev = np.linalg.eigvals(J[:, :2] + np.eye(2))
        return tuple(complex(v) for v in sorted(ev, key=lambda z: -abs(z)))


def _null_vector(J: FloatArray) -> FloatArray:
    """Unit vector spanning the null space of the full-rank ``(n-1) x n`` matrix ``J``."""
    if J.shape == (1, 2):
        t = np.array([-J[0, 1], J[0, 0]])
    elif J.shape == (2, 3):
        t = np.cross(J[0], J[1])
    else:  # pragma: no cover - only the two systems above
        t = np.linalg.svd(J)[2][-1]
    return t / np.linalg.norm(t)


# ---------------------------------------------------------------------------------------------
# Path following
# ---------------------------------------------------------------------------------------------
#: A branch whose accepted steps stay below STALL_FRACTION * ds_max for STALL_STEPS steps in a
#: row has stalled: it is ended (a slip branch close to grazing jumps to the grazing orbit).
STALL_FRACTION, STALL_STEPS = 1e-5, 25

@dataclass(slots=True)
class _Segment:
    """A branch of periodic orbits of one kind, in the order it was followed."""

    kind: str
    points: list[_Point]
    start: str  # "hopf", "grazing", "seed ..."
    start_reason: str = ""  # for a branch followed both ways from a seed: why the start ends
    end: str = ""  # why it ended: "grazing", "grazing (known)", "hopf", "range", "failed", ...
    name: str = ""
    hopf_u: float | None = None  # the Hopf point it was started at or ended at


class _Continuer:
    def __init__(self, params: Parameters, settings: ContinuationSettings) -> None:
        self.params = params
        self.s = settings
        self.maps = _Maps(params, settings)
        self.stick = _StickSlip(self.maps)
        self.slip = _Slip(self.maps)

    # -- Newton ------------------------------------------------------------------------------
    def _point(self, system, y: FloatArray, ret: _Return, F: FloatArray, t_skip: float,
               previous: FloatArray | None) -> _Point | None:
        J = system.jacobian(y, F, t_skip)
        if J is None or not np.all(np.isfinite(J)):
            return None
        t = _null_vector(J)
        if previous is not None and float(t @ previous) < 0:
            t = -t
        return _Point(y=y, ret=ret, J=J, tangent=t, multipliers=system.multipliers(J))

    def correct(self, system, y_guess: FloatArray, J: FloatArray, t_skip: float,
                constraint: tuple[FloatArray, FloatArray] | None,
                fixed: int | None = None) -> tuple[FloatArray, _Return, FloatArray] | None:
        """Chord Newton on ``F(y) = 0`` plus either the arclength condition
        ``t . (y - y_pred) = 0`` (``constraint = (t, y_pred)``) or ``y[fixed] = y_guess[fixed]``.
        ``J`` is refreshed once if the chord iteration stalls."""
        y = y_guess.copy()
        tol = self.s.newton_tol
        refreshed = False
        previous_norm = math.inf
        for _ in range(self.s.max_newton):
            F, ret = system.residual(y, t_skip)
            if F is None:
                return None
            norm = float(np.max(np.abs(F)))
            if norm < tol:
                return y, ret, F
            if norm > 0.5 * previous_norm:
                if refreshed or norm > 2 * previous_norm:
                    return None
                J_new = system.jacobian(y, F, t_skip)
                if J_new is None:
                    return None
                J = J_new
                refreshed = True
            previous_norm = norm
            if constraint is not None:
                t, y_pred = constraint
                A = np.vstack([J, t])
                b = np.concatenate([-F, [-(t @ (y - y_pred))]])
            else:
                row = np.zeros(system.dim)
                row[fixed] = 1.0
                A = np.vstack([J, row])
                b = np.concatenate([-F, [-(y[fixed] - y_guess[fixed])]])
            try:
                dy = np.linalg.solve(A, b)
            except np.linalg.LinAlgError:
                return None
            y = y + dy
        return None

    def follow(self, system, first: list[_Point], start: str, ds0: float) -> _Segment:
        """Pseudo-arclength continuation from the points ``first`` along the last one's
        tangent."""
        seg = _Segment(kind=system.kind, points=list(first), start=start)
        s = self.s
        ds = ds0
        U = system.U
        stalled = 0
        while True:
            p = seg.points[-1]
            if len(seg.points) >= s.max_points:
                seg.end = "max_points"
                break
            t = p.tangent
            # Resolution: |du| <= u_step (the predictor's 0.95 u_step leaves room for the
            # corrector).
            ds_try = min(ds, s.ds_max, 0.95 * s.u_step / max(abs(t[U]), 1e-12))
            t_skip = 0.2 * p.ret.period
            system.near(p.ret)
            nxt = None
            while ds_try >= s.ds_min:
                y_pred = p.y + ds_try * t
                res = self.correct(system, y_pred, p.J, t_skip, (t, y_pred))
                if res is not None:
                    y, ret, F = res
                    if system is self.stick and ret.period > 3.0 * p.ret.period + 1.0:
                        res = None  # jumped to another family (several sticks per period)
                    d_omega = abs(ret.omega_l[1] - p.ret.omega_l[1])
                    if res is not None and d_omega > 2.0 * s.omega_step and (
                            ds_try > 20 * s.ds_min):
                        # Too coarse in amplitude: a shorter step.
                        ds_try *= max(0.1, 0.8 * s.omega_step / d_omega)
                        continue
                if res is not None:
                    nxt = self._point(system, y, ret, F, t_skip, t)
                    if nxt is not None:
                        break
                ds_try *= 0.5
            if nxt is None:
                periods = [q.ret.period for q in seg.points]
                diverging = len(periods) > 3 and periods[-1] > 4 * float(np.median(periods))
                seg.end = "period diverges" if diverging else "failed"
                log.info("  %s branch ends (%s) at u_c = %.6f V", system.kind, seg.end, p.y[U])
                break
            # Grazing on a slip branch: m changes sign.
            if system is self.slip and nxt.y[1] < 0.0 <= p.y[1]:
                g = self.grazing_from_slip(p, nxt)
                if g is not None:
                    seg.points.append(g)
                    seg.end = "grazing"
                    break
            seg.points.append(nxt)
            u = nxt.y[U]
            if len(seg.points) % 100 == 0:
                log.info("  %s branch: %d orbits, at u_c = %.6f V", system.kind,
                         len(seg.points), u)
            if not s.u_min <= u <= s.u_max:
                seg.end = "range"
                break
            if system is self.slip and max(abs(m) for m in nxt.multipliers) > s.max_multiplier:
                seg.end = "multiplier above max_multiplier"
                log.info("  slip branch ends at u_c = %.6f V: multiplier %.3g", u,
                         max(abs(m) for m in nxt.multipliers))
                break
            if system is self.slip and self._at_hopf(seg):
                seg.end = "hopf"
                break
            if system is self.stick:
                reach = min(s.ds_max, 0.95 * s.u_step / max(abs(nxt.tangent[U]), 1e-12))
                g = self.grazing_from_stick(seg, reach)
                if g is not None:
                    last = seg.points[-1]
                    seg.points.append(_Point(y=np.array([g.y[0], g.y[2]]), ret=g.ret, J=last.J,
                                             tangent=last.tangent,
                                             multipliers=last.multipliers, grazing=True,
                                             twin=g))
                    seg.end = "grazing"
                    break
            # A branch that creeps on with tiny steps (a nearly singular map: a friction law
            # with infinite slope at omega = 0 near grazing, or a very sharp Stribeck drop).
            amplitude = nxt.ret.omega_l[1] - nxt.ret.omega_l[0]
            stalled = stalled + 1 if ds_try < STALL_FRACTION * s.ds_max else 0
            if stalled >= STALL_STEPS:
                if system is self.slip and 0.0 < nxt.y[1] < 0.05 * amplitude:
                    g = self.grazing_at(nxt)
                    if g is not None and (g.y - nxt.y) @ nxt.tangent > 0:
                        seg.points.append(g)
                        seg.end = "grazing"
                        break
                seg.end = "stalled"
                log.info("  %s branch stalls at u_c = %.6f V", system.kind, nxt.y[U])
                break
            ds = min(ds_try * (1.5 if ds_try == ds else 1.0), s.ds_max)
        log.info("  %s branch: %d orbits, end: %s", system.kind, len(seg.points), seg.end)
        return seg

    # -- branch ends ---------------------------------------------------------------------------
    def _at_hopf(self, seg: _Segment) -> bool:
        """A slip branch has shrunk back to (nearly) an equilibrium: its peak-to-peak amplitude
        decreases and is below that of the first orbit of a branch born at a Hopf point."""
        if len(seg.points) < 3:
            return False
        p, q = seg.points[-1], seg.points[-2]
        amp = p.ret.omega_l[1] - p.ret.omega_l[0]
        amp_prev = q.ret.omega_l[1] - q.ret.omega_l[0]
        omega = 0.5 * (p.ret.omega_l[0] + p.ret.omega_l[1])
        return amp < amp_prev and amp < 1.5 * 2.0 * self.s.hopf_amplitude * omega

    def grazing_from_slip(self, before: _Point, after: _Point) -> _Point | None:
        """The grazing orbit (m = 0) between two slip-branch points with m of either sign."""
        m0, m1 = before.y[1], after.y[1]
        y = before.y + (after.y - before.y) * (m0 / (m0 - m1))
        y[1] = 0.0
        t_skip = 0.2 * before.ret.period
        self.slip.near(before.ret)
        res = self.correct(self.slip, y, after.J, t_skip, None, fixed=1)
        if res is None:
            return None
        y, ret, F = res
        pt = self._point(self.slip, y, ret, F, t_skip, before.tangent)
        if pt is not None:
            pt.grazing = True
        return pt

    def grazing_at(self, near: _Point) -> _Point | None:
        """The grazing orbit (m = 0) by Newton in (w, u) from the slip orbit ``near``, with a
        fresh Jacobian at m = 0 (for maps that are singular in m there)."""
        y = near.y.copy()
        y[1] = 0.0
        t_skip = 0.2 * near.ret.period
        self.slip.near(near.ret)
        F, _ = self.slip.residual(y, t_skip)
        J = self.slip.jacobian(y, F, t_skip) if F is not None else None
        res = self.correct(self.slip, y, J, t_skip, None, fixed=1) if J is not None else None
        if res is None:
            return None
        yg, ret, Fg = res
        pt = self._point(self.slip, yg, ret, Fg, t_skip, near.tangent)
        if pt is not None:
            pt.grazing = True
        return pt

    def grazing_from_stick(self, seg: _Segment, reach: float) -> _Point | None:
        """When the stick time of a stick-slip branch heads to 0 within the next step (of
        length ``reach``), solve for the grazing orbit (a slip orbit with m = 0) and end the
        branch there."""
        if len(seg.points) < 2:
            return None
        p, q = seg.points[-1], seg.points[-2]
        # The stick time tau vanishes like sqrt(distance): extrapolate tau^2 linearly.
        a, b = q.ret.stick_time ** 2, p.ret.stick_time ** 2
        dist = float(np.linalg.norm(p.y - q.y))
        if not (b < a) or dist == 0.0:
            return None
        remaining = b / (a - b) * dist
        if remaining > reach and p.ret.stick_time > 1e-3 * p.ret.period:
            return None
        y = np.array([p.y[0], 0.0, p.y[1]])
        t_skip = 0.2 * p.ret.period
        self.slip.near(p.ret)
        F, _ = self.slip.residual(y, t_skip)
        if F is None:
            return None
        J = self.slip.jacobian(y, F, t_skip)
        if J is None:
            return None
        res = self.correct(self.slip, y, J, t_skip, None, fixed=1)
        if res is None:
            return None
        yg, ret, Fg = res
        # Ahead of the last point, and not far.
        step = np.array([yg[0], yg[2]]) - p.y
        if float(step @ p.tangent) <= 0 or np.linalg.norm(step) > 3 * max(remaining, 1e-3):
            return None
        pt = self._point(self.slip, yg, ret, Fg, t_skip, None)
        if pt is None:
            return None
        pt.grazing = True
        return pt

    # -- starting points -----------------------------------------------------------------------
    def from_hopf(self, u_h: float, omega_h: float) -> _Point | None:
        """The first slip orbit of the branch born at the Hopf point ``(u_h, omega_h)``."""
        J = jacobian(self.params, omega_h)
        ev, vecs = np.linalg.eig(J)
        i = int(np.argmax(ev.imag))
        lam, v = ev[i], vecs[:, i]
        freq = float(lam.imag)
        v_l = v[1] + v[2]  # omega_l = omega_u + alpha_dot
        amp = self.s.hopf_amplitude * omega_h
        eps = amp / abs(v_l)
        phase = -np.conj(v_l) / abs(v_l)  # where Re(v_l e^{i phi}) = -|v_l|: omega_l minimal
        w0 = omega_h + eps * float((v[1] * phase).real)
        m0 = omega_h - amp
        y = np.array([w0, m0, u_h])
        period = 2 * math.pi / freq
        t_skip = 0.25 * period
        self.slip.gate = omega_h  # the minimum of a small orbit lies below omega_eq
        F, _ = self.slip.residual(y, t_skip)
        if F is None:
            return None
        J0 = self.slip.jacobian(y, F, t_skip)
        if J0 is None:
            return None
        res = self.correct(self.slip, y, J0, t_skip, None, fixed=1)
        if res is None:
            return None
        y, ret, F = res
        pt = self._point(self.slip, y, ret, F, t_skip, None)
        if pt is None:
            return None
        if pt.tangent[1] > 0:  # grow: the minimum of omega_l decreases
            pt.tangent = -pt.tangent
        return pt

    def hopf_end(self, u_h: float, omega_h: float, like: _Point) -> _Point:
        """The Hopf point itself as the zero-amplitude end of a slip branch."""
        y = np.array([omega_h, omega_h, u_h])
        ret = _Return(w=omega_h, m=omega_h, period=like.ret.period, stuck=False, ok=True,
                      stick_time=0.0, omega_l=(omega_h, omega_h), omega_u=(omega_h, omega_h))
        return _Point(y=y, ret=ret, J=like.J, tangent=like.tangent,
                      multipliers=like.multipliers, hopf=True)

    def stick_from_grazing(self, g: _Point) -> list[_Point] | None:
        """First points of the stick-slip branch leaving the grazing orbit ``g`` (a slip-branch
        point): ``g`` itself as a stick-slip point, then the first converged stick-slip
        orbit."""
        w, u = float(g.y[0]), float(g.y[2])
        # The stick side is where the virtual return dips below 0: -grad of P_m in (w, u).
        n = -np.array([g.J[1, 0], g.J[1, 2]])
        n /= np.linalg.norm(n)
        t_skip = 0.2 * g.ret.period
        self.stick.near(g.ret)
        for delta in (1e-4, 1e-3, 1e-5):
            y_in = np.array([w, u]) + delta * n
            F, ret = self.stick.residual(y_in, t_skip)
            if F is None:
                continue
            J = self.stick.jacobian(y_in, F, t_skip)
            if J is None:
                continue
            t = _null_vector(J)
            if t @ n < 0:
                t = -t
            # Step along the branch into the stick side and correct.
            ds = max(10 * delta, 1e-3)
            y_pred = np.array([w, u]) + ds * t
            res = self.correct(self.stick, y_pred, J, t_skip, (t, y_pred))
            if res is None:
                continue
            y, ret, F = res
            pt = self._point(self.stick, y, ret, F, t_skip, t)
            if pt is None:
                continue
            # The grazing orbit as a stick-slip point: its multiplier is the stick-slip side's
            # limit, taken from the next point.
            first = _Point(y=np.array([g.y[0], g.y[2]]), ret=g.ret, J=pt.J, tangent=pt.tangent,
                           multipliers=pt.multipliers, grazing=True, twin=g)
            return [first, pt]
        return None

    def slip_from_grazing(self, g: _Point) -> list[_Point]:
        """The grazing orbit (the ``twin`` of the stick-slip branch's end point) as the first
        point of the slip branch leaving it, into m > 0."""
        twin = g.twin if g.twin is not None else g
        t = twin.tangent.copy()
        if t[1] < 0:
            t = -t
        return [_Point(y=twin.y.copy(), ret=twin.ret, J=twin.J, tangent=t,
                       multipliers=twin.multipliers, grazing=True, twin=g)]

    def seed(self, u: float) -> _Point | None:
        """The stick-slip cycle reached from rest at ``u`` (None if it is not one)."""
        s = self.s
        res = simulate(self.params, u, np.array([0.0, 400.0]), rtol=1e-9)
        sw = res.switches
        ba = sw[(sw.disc == "lower") & (sw.from_mode == 0) & (sw.to_mode == 1)].t.to_numpy()
        if ba.size < 4 or ba[-1] < 300.0:
            return None
        r = flow(self.params, u, res.final_state, t0=res.t_final, t_end=res.t_final + 600.0,
                 stop_switch=("lower", 0, 1), rtol=s.rtol, atol=s.atol)
        if r.stopped_by != "switch":
            return None
        period = float(np.diff(ba[-3:]).mean())
        y = np.array([r.state.omega_u, u])
        t_skip = 0.2 * period
        self.stick.gate = math.inf
        F, ret = self.stick.residual(y, t_skip)
        if F is None:
            return None
        J = self.stick.jacobian(y, F, t_skip)
        if J is None:
            return None
        res2 = self.correct(self.stick, y, J, t_skip, None, fixed=1)
        if res2 is None:
            return None
        y, ret, F = res2
        return self._point(self.stick, y, ret, F, t_skip, None)


# ---------------------------------------------------------------------------------------------
# Equilibria and Hopf points
# ---------------------------------------------------------------------------------------------
def _max_real(params: Parameters, omega: float) -> float:
    return float(np.max(np.linalg.eigvals(jacobian(params, omega)).real))


def hopf_points(params: Parameters, omega_max: float) -> list[tuple[float, float, float]]:
    """Hopf points of the isolated equilibria with ``0 < omega_eq <= omega_max``:
    ``(u_c [V], omega_eq [rad/s], frequency [rad/s])``, where the largest real part of the
    eigenvalues of the linearisation changes sign (a complex pair crossing the imaginary
    axis), by ascending ``omega_eq``."""
    grid = np.unique(np.concatenate([np.geomspace(1e-6, omega_max, 1500),
                                     np.linspace(1e-3, omega_max, 1500)]))
    vals = np.array([_max_real(params, w) for w in grid])
    out = []
    for i in np.flatnonzero(np.sign(vals[1:]) != np.sign(vals[:-1])):
        w = brentq(lambda x: _max_real(params, x), grid[i], grid[i + 1], xtol=1e-15,
                   rtol=4 * np.finfo(float).eps)
        ev = np.linalg.eigvals(jacobian(params, w))
        freq = float(np.max(np.abs(ev.imag)))
        if freq > 0:
            out.append((float(voltage_at(params, w)), float(w), freq))
    return out


# ---------------------------------------------------------------------------------------------
# Following every periodic branch
# ---------------------------------------------------------------------------------------------
def _periodic_segments(cont: _Continuer, hopfs: list[tuple[float, float, float]]
                       ) -> tuple[list[list[_Segment]], list[str]]:
    """Paths of periodic branches (each a list of segments joined at grazing orbits), from the
    Hopf points and the seeds; and notes on what could not be done."""
    s = cont.s
    paths: list[list[_Segment]] = []
    notes: list[str] = []
    grazings: list[FloatArray] = []  # (w, u) of the grazing orbits reached so far
    reached_hopf: set[int] = set()

    def nearest_hopf(u: float) -> int | None:
        return int(np.argmin([abs(h[0] - u) for h in hopfs])) if hopfs else None

    def known(g: _Point) -> bool:
        key = np.array([g.y[0], g.y[-1]])
        scale = max(1.0, abs(key[0]))
        return any(np.linalg.norm(key - k) < 1e-5 * scale for k in grazings)

    def run(path: list[_Segment]) -> None:
        """Switch families at every grazing end and follow on, until another end."""
        while path[-1].end == "grazing":
            g = path[-1].points[-1]
            if known(g):
                path[-1].end = "grazing (known)"
                return
            grazings.append(np.array([g.y[0], g.y[-1]]))
            if path[-1].kind == ORBIT_SLIP:
                first = cont.stick_from_grazing(g)
                system = cont.stick
            else:
                first = cont.slip_from_grazing(g)
                system = cont.slip
            if first is None:
                notes.append(f"no {system.kind} branch could be started at the grazing orbit "
                             f"at u_c = {g.y[-1]:.6f} V")
                return
            log.info("  grazing at u_c = %.6f V: following the %s branch", g.y[-1],
                     system.kind)
            path.append(cont.follow(system, first, "grazing", 1e-3))
        if path[-1].end == "hopf" and (k := nearest_hopf(path[-1].points[-1].y[-1])) is not None:
            last = path[-1].points[-1]
            u_h, omega_h, _ = hopfs[k]
            path[-1].points.append(cont.hopf_end(u_h, omega_h, last))
            path[-1].hopf_u = u_h
            reached_hopf.add(k)

    for k, (u_h, omega_h, _) in enumerate(hopfs):
        if k in reached_hopf or not s.u_min <= u_h <= s.u_max:
            continue
        log.info("branch from the Hopf point at u_c = %.6f V", u_h)
        first = cont.from_hopf(u_h, omega_h)
        if first is None:
            notes.append(f"no periodic orbit could be started at the Hopf point u_c = {u_h:.6f}"
                         " V")
            continue
        reached_hopf.add(k)
        seg = cont.follow(cont.slip, [first], "hopf", 0.5 * s.hopf_amplitude * omega_h)
        seg.hopf_u = u_h
        path = [seg]
        run(path)
        paths.append(path)

    for u in s.seeds:
        if not s.u_min <= u <= s.u_max:
            continue
        pt = cont.seed(u)
        if pt is None:
            notes.append(f"the simulation from rest at the seed u_c = {u} V ends on no "
                         "stick-slip cycle")
            continue
        if _on_known_branch(paths, pt):
            log.info("seed at u_c = %.4f V lies on a branch already found", u)
            continue
        log.info("branch from the simulated stick-slip cycle at u_c = %.4f V", u)
        back_first = _Point(y=pt.y, ret=pt.ret, J=pt.J, tangent=-pt.tangent,
                            multipliers=pt.multipliers)
        back = cont.follow(cont.stick, [back_first], "seed", 1e-3)
        fwd = cont.follow(cont.stick, [pt], "seed", 1e-3)
        for pnt in back.points:  # one orientation along the merged segment
            pnt.tangent = -pnt.tangent
        merged = _Segment(kind=ORBIT_STICK_SLIP, points=back.points[::-1] + fwd.points[1:],
                          start=f"seed at {u:g} V, followed back to: {back.end}", end=fwd.end,
                          start_reason=back.end)
        path = [merged]
        run(path)
        if back.end == "grazing":  # follow on from the other end too, and join the two
            other = [_reversed(merged)]
            other[0].end = "grazing"
            run(other)
            path = [_reversed(seg) for seg in reversed(other[1:])] + path
        paths.append(path)
    for path in paths:
        for seg in path:
            last = seg.points[-1]
            if seg.end == "multiplier above max_multiplier":
                notes.append(f"a {seg.kind} branch was not followed beyond u_c = "
                             f"{last.y[-1]:.4f} V, where its Floquet multiplier exceeds "
                             f"max_multiplier = {s.max_multiplier:g} (single shooting)")
            elif seg.end in ("failed", "max_points", "stalled"):
                notes.append(f"a {seg.kind} branch ends at u_c = {last.y[-1]:.4f} V "
                             f"({seg.end})")
            if seg.start_reason in ("failed", "max_points", "stalled"):
                notes.append(f"a {seg.kind} branch ends at u_c = {seg.points[0].y[-1]:.4f} V "
                             f"({seg.start_reason})")
    return paths, notes


def _reversed(seg: _Segment) -> _Segment:
    """``seg`` followed the other way."""
    points = [_Point(y=p.y, ret=p.ret, J=p.J, tangent=-p.tangent, multipliers=p.multipliers,
                     grazing=p.grazing, hopf=p.hopf, twin=p.twin) for p in reversed(seg.points)]
    return _Segment(kind=seg.kind, points=points, start=seg.end, end=seg.start_reason or seg.start,
                    name=seg.name, hopf_u=seg.hopf_u)


def _on_known_branch(paths: list[list[_Segment]], pt: _Point) -> bool:
    w, u = pt.y[0], pt.y[-1]
    for path in paths:
        for seg in path:
            if seg.kind != ORBIT_STICK_SLIP:
                continue
            for a, b in zip(seg.points[:-1], seg.points[1:], strict=False):
                ua, ub = a.y[-1], b.y[-1]
                if min(ua, ub) <= u <= max(ua, ub) and ua != ub:
                    wi = a.y[0] + (b.y[0] - a.y[0]) * (u - ua) / (ub - ua)
                    if abs(wi - w) < 1e-3 * max(1.0, abs(w)):
                        return True
    return False


# ---------------------------------------------------------------------------------------------
# The diagram: table and labelled points
# ---------------------------------------------------------------------------------------------
def _u_grid(s: ContinuationSettings) -> FloatArray:
    n = int(math.floor((s.u_max - s.u_min) / s.u_step + 1e-9))
    return np.round(s.u_min + s.u_step * np.arange(n + 1), 12)


def _row(branch: str, kind: str, u: float, omega_max: float, omega_min: float, *,
         omega_eq: float = math.nan, period: float = math.nan, stable: bool,
         max_abs_multiplier: float = math.nan, stick_fraction: float = math.nan,
         max_real_eigenvalue: float = math.nan, orbit: str = "", mark: str = "") -> dict:
    return {"branch": branch, "kind": kind, "u_c": float(u), "omega_max": float(omega_max),
            "omega_min": float(omega_min), "omega_eq": float(omega_eq), "period": float(period),
            "stable": bool(stable), "max_abs_multiplier": float(max_abs_multiplier),
            "stick_fraction": float(stick_fraction),
            "max_real_eigenvalue": float(max_real_eigenvalue), "orbit": orbit, "label": mark,
            "section_omega_u": math.nan, "section_omega_l": math.nan}


def _equilibrium_rows(params: Parameters, s: ContinuationSettings, u_E: float,
                      hopfs: list[tuple[float, float, float]], set_stable: Callable[[float], bool]
                      ) -> list[dict]:
    grid = _u_grid(s)
    rows = []
    # e1: the equilibrium set, omega = 0 (eqs. 8-9), up to A.
    for u in [*grid[grid < u_E], u_E] if s.u_min <= u_E else grid[grid < u_E]:
        if u > s.u_max:
            break
        rows.append(_row("e1", KIND_EQUILIBRIUM_SET, u, 0.0, 0.0, omega_eq=0.0,
                         stable=set_stable(u), mark="A" if u == u_E else ""))
    # Isolated equilibria (eq. 6), split where their stability changes.
    df = equilibrium_branch(params, grid[grid > u_E])
    iso = []
    if s.u_min <= u_E <= s.u_max:
        mr = _max_real(params, 1e-9 * max(1.0, params.omega_sl))
        iso.append({"u": u_E, "omega": 0.0, "root": 0, "max_real": mr, "label": "A"})
    for r in df.itertuples():
        iso.append({"u": r.u_c, "omega": r.omega_eq, "root": r.root,
                    "max_real": r.max_real_eigenvalue, "label": ""})
    number = 2
    for root in sorted({r["root"] for r in iso}):
        seq = sorted((r for r in iso if r["root"] == root), key=lambda r: r["u"])
        segment: list[dict] = []
        for r in seq:
            stable = r["max_real"] < 0.0
            if segment and (segment[-1]["max_real"] < 0.0) != stable:
                # A Hopf point between the two rows ends this segment and starts the next.
                lo, hi = segment[-1]["u"], r["u"]
                inside = [(h, w) for (h, w, _) in hopfs if lo < h < hi]
                joint = None
                if inside:
                    h, w = inside[0]
                    joint = {"u": h, "omega": w, "root": root, "max_real": 0.0, "label": ""}
                    segment.append({**joint, "max_real": -0.0 if not stable else 0.0})
                rows += _iso_rows(segment, f"e{number}")
                number += 1
                segment = [joint] if joint else []
            segment.append(r)
        if segment:
            rows += _iso_rows(segment, f"e{number}")
            number += 1
    return rows


def _iso_rows(segment: list[dict], name: str) -> list[dict]:
    # The segment's stability is that of its interior (a Hopf end point is marginal).
    inner = [r for r in segment if r["max_real"] != 0.0] or segment
    stable = bool(np.median([r["max_real"] for r in inner]) < 0.0)
    return [_row(name, KIND_EQUILIBRIUM, r["u"], r["omega"], r["omega"], omega_eq=r["omega"],
                 stable=stable, max_real_eigenvalue=r["max_real"], mark=r["label"])
            for r in segment]


def _orbit_row(name: str, kind: str, p: _Point, mark: str = "") -> dict:
    r = p.ret
    mult = max((abs(m) for m in p.multipliers), default=math.nan)
    period = r.period
    row = _row(name, KIND_PERIODIC, p.y[-1], r.omega_l[1], max(r.omega_l[0], 0.0),
               period=period, stable=bool(mult < 1.0), max_abs_multiplier=mult,
               stick_fraction=0.0 if p.hopf else r.stick_time / period, orbit=kind,
               mark=mark)
    row["section_omega_u"] = float(p.y[0])
    row["section_omega_l"] = 0.0 if p.y.size == 2 else max(float(p.y[1]), 0.0)
    return row


def _hermite_extremum(s0, s1, u0, u1, d0, d1) -> tuple[float, float]:
    """Extremum of the cubic Hermite interpolant of u(s) on [s0, s1]: (s*, u*)."""
    h = s1 - s0
    # u(x) = a + b x + c x^2 + d x^3 with x in [0, 1]
    a, b = u0, d0 * h
    c = 3 * (u1 - u0) - (2 * d0 + d1) * h
    d = 2 * (u0 - u1) + (d0 + d1) * h
    roots = np.roots([3 * d, 2 * c, b]) if abs(d) > 1e-300 else np.roots([2 * c, b])
    roots = [float(x.real) for x in np.atleast_1d(roots) if abs(x.imag) < 1e-12 and
             -1e-9 <= x.real <= 1 + 1e-9]
    x = roots[0] if roots else (0.0 if abs(d0) < abs(d1) else 1.0)
    return s0 + x * h, a + b * x + c * x**2 + d * x**3


def _turning_points(paths: list[list[_Segment]]) -> list[dict]:
    """Turning points in u_c along each path: at a grazing corner (discontinuous fold) or
    inside a segment (smooth fold, refined by Hermite interpolation)."""
    folds = []
    for path in paths:
        seq: list[tuple[_Segment, int]] = []
        for seg in path:
            start = 1 if seq and seg.points[0].grazing else 0
            seq += [(seg, i) for i in range(start, len(seg.points))]
        for k in range(1, len(seq) - 1):
            (sa, ia), (sb, ib), (sc, ic) = seq[k - 1], seq[k], seq[k + 1]
            ua, ub, uc = sa.points[ia].y[-1], sb.points[ib].y[-1], sc.points[ic].y[-1]
            if (ub - ua) * (uc - ub) >= 0:
                continue
            pb = sb.points[ib]
            kind = "max" if ub > ua else "min"
            if pb.grazing and (sb is not sc or sa is not sb):
                # The corner: the orbit that grazes is the turning point.
                before = sa if sa is not sb else sb
                after = sc if sc is not sb else sb
                folds.append({"u_c": ub, "omega_max": pb.ret.omega_l[1], "omega_min": 0.0,
                              "period": pb.ret.period, "kind": kind,
                              "type": "discontinuous fold", "grazing": True,
                              "segments": (before, after), "point": pb})
                continue
            # Smooth fold between seq[k-1] and seq[k+1]: where t_U changes sign.
            U = sb.points[ib].y.size - 1
            pts = [sa.points[ia], pb, sc.points[ic]]
            j = 0 if pts[0].tangent[U] * pts[1].tangent[U] <= 0 else 1
            p0, p1 = pts[j], pts[j + 1]
            ds = float(np.linalg.norm(p1.y - p0.y))
            s_star, u_star = _hermite_extremum(0.0, ds, p0.y[U], p1.y[U], p0.tangent[U],
                                               p1.tangent[U])
            f = s_star / ds if ds else 0.0
            folds.append({"u_c": u_star,
                          "omega_max": p0.ret.omega_l[1] + f * (p1.ret.omega_l[1]
                                                                - p0.ret.omega_l[1]),
                          "omega_min": max(p0.ret.omega_l[0] + f * (p1.ret.omega_l[0]
                                                                    - p0.ret.omega_l[0]), 0.0),
                          "period": p0.ret.period + f * (p1.ret.period - p0.ret.period),
                          "kind": kind, "type": "fold", "grazing": False,
                          "segments": (sb, sb), "point": pb})
    return folds


@dataclass(frozen=True, slots=True)
class Diagram:
    """The bifurcation diagram of one parameter set.

    ``table``: one row per computed equilibrium or orbit (the columns of :data:`UNITS`, plus
    ``orbit``: ``slip`` or ``stick-slip`` for periodic rows); ``points``: the labelled points
    and the rest of ``points.json`` (see :func:`bifurcation_diagram`).
    """

    params: Parameters
    settings: ContinuationSettings
    table: pd.DataFrame
    points: dict[str, Any]

    def write(self, folder: str | Path) -> tuple[Path, Path]:
        """Write ``continuation.csv`` and ``points.json`` into ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        csv = folder / "continuation.csv"
        self.table.to_csv(csv, index=False, float_format="%.12g")
        js = folder / "points.json"
        js.write_text(json.dumps(_jsonable(self.points), indent=2, allow_nan=False) + "\n")
        return csv, js


def load_diagram(folder: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """``continuation.csv`` and ``points.json`` of ``folder`` (as written by
    :meth:`Diagram.write`)."""
    folder = Path(folder)
    table = pd.read_csv(folder / "continuation.csv", keep_default_na=False,
                        na_values=[""], dtype={"branch": str, "kind": str, "orbit": str,
                                               "label": str})
    for col in ("orbit", "label"):
        table[col] = table[col].fillna("")
    return table, json.loads((folder / "points.json").read_text())


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _point_entry(u: float | None, omega: float | None, kind: str | None, description: str,
                 **extra: Any) -> dict[str, Any]:
    entry: dict[str, Any] = {"u_c": u, "omega_l": omega, "type": kind,
                             "description": description}
    entry.update(extra)
    return entry


def _absent(description: str, reason: str) -> dict[str, Any]:
    return _point_entry(None, None, None, description, absent_reason=reason)


def bifurcation_diagram(params: Parameters, settings: ContinuationSettings | None = None
                        ) -> Diagram:
    """The bifurcation diagram of model (1)-(4) in ``u_c`` (Fig. 9; module docstring).

    Parameters
    ----------
    params : Parameters
        The parameter set (its friction laws, eqs. 3-4).
    settings : ContinuationSettings, optional
        Range, resolution and tolerances.

    Returns
    -------
    Diagram
        ``table`` as in ``continuation.csv``; ``points`` as in ``points.json``: ``A``-``E``
        (each ``{u_c [V], omega_l [rad/s], type, description, ...}``; ``omega_l`` is
        ``omega_eq`` for A-C and the maximum of ``omega_l`` over the orbit for D, E; an absent
        point has ``u_c = null`` and an ``absent_reason``), ``grazing`` and ``folds`` (every
        grazing orbit and turning point), ``hopf`` (all Hopf points with their criticality),
        ``branches`` (kind, ends, size of each branch), ``checks`` (the thresholds of
        :func:`stickslip.thresholds.compute_thresholds` to compare with), ``settings``,
        ``statistics`` (seconds, return-map evaluations) and ``notes``.
    """
    s = settings or ContinuationSettings()
    started = time.perf_counter()
    th = compute_thresholds(params)
    u_E = float(th.u_E.value)
    top = equilibrium_branch(params, [s.u_max])
    omega_top = float(top.omega_eq.max()) if len(top) else 10.0
    hopfs = hopf_points(params, 1.5 * omega_top + 1.0)
    cont = _Continuer(params, s)
    paths, notes = _periodic_segments(cont, hopfs)

    las = th.intervals.las_equilibrium_set + th.intervals.lyapunov_stable_equilibrium_set

    def set_stable(u: float) -> bool:
        return any(lo <= u <= hi for lo, hi in las)

    rows = _equilibrium_rows(params, s, u_E, hopfs, set_stable)
    number = 1
    branches: dict[str, dict[str, Any]] = {}
    seg_names: dict[int, str] = {}
    for path in paths:
        for seg in path:
            seg.name = f"p{number}"
            seg_names[id(seg)] = seg.name
            number += 1
            for pt in seg.points:
                rows.append(_orbit_row(seg.name, seg.kind, pt,
                                       "grazing" if pt.grazing else ("hopf" if pt.hopf else "")))
            us = [pt.y[-1] for pt in seg.points]
            branches[seg.name] = {"kind": KIND_PERIODIC, "orbit": seg.kind, "start": seg.start,
                                  "end": seg.end, "points": len(seg.points),
                                  "u_c_range": [min(us), max(us)]}
    table = pd.DataFrame(rows)[COLUMNS]

    # -- labelled points ---------------------------------------------------------------------
    points: dict[str, Any] = {"parameter_set": params.name,
                              "units": {"u_c": "V", "omega_l": "rad/s", "omega_max": "rad/s",
                                        "omega_min": "rad/s", "period": "s",
                                        "frequency": "rad/s"}}
    if s.u_min <= u_E <= s.u_max:
        points["A"] = _point_entry(
            u_E, 0.0, "non-smooth bifurcation of equilibria",
            "the equilibrium set E (eqs. 8-9) shrinks to a point and continues as the branch "
            "of isolated equilibria (eq. 7: u_E)", branches=["e1", _branch_at(table, u_E)])
    else:
        points["A"] = _absent("u_E, eq. (7)", f"u_E = {u_E:.6g} V lies outside the range")
    hopf_entries = []
    for u_h, omega_h, freq in hopfs:
        crit = _criticality(paths, u_h)
        hopf_entries.append(_point_entry(u_h, omega_h, crit, "Hopf bifurcation of the isolated "
                                         "equilibria (a complex pair of eigenvalues crosses "
                                         "the imaginary axis)", frequency=freq,
                                         period=2 * math.pi / freq))
    # B: where the isolated equilibria lose stability as u_c grows (u_h1), C: where they
    # regain it (u_h2); a Stribeck curve with negative damping from 0+ (Fig. 8a) has no B.
    hopf_in = [h for h in hopf_entries if s.u_min <= h["u_c"] <= s.u_max]
    losing = [h for h in hopf_in if _loses_stability(params, h["omega_l"])]
    gaining = [h for h in hopf_in if not _loses_stability(params, h["omega_l"])]
    points["B"] = losing[0] if losing else _absent(
        "Hopf point where the equilibria lose stability (u_h1, eq. 16)",
        "no Hopf point where the isolated equilibria lose stability in the range")
    points["C"] = gaining[-1] if gaining else _absent(
        "Hopf point where the equilibria regain stability (u_h2, eq. 16)",
        "no Hopf point where the isolated equilibria regain stability in the range")
    folds = _turning_points(paths)
    fold_entries = []
    for f in folds:
        a, b = f["segments"]
        names = sorted({seg_names[id(a)], seg_names[id(b)]})
        desc = ("the periodic branch turns at a grazing orbit (it touches omega_l = 0 with "
                "zero stick time); the Floquet multipliers jump across the unit circle"
                if f["grazing"] else "a Floquet multiplier passes through +1")
        fold_entries.append(_point_entry(f["u_c"], f["omega_max"], f["type"], desc,
                                         omega_max=f["omega_max"], omega_min=f["omega_min"],
                                         period=f["period"], turn=f["kind"], branches=names))
    # D: the lowest turning point where the branch turns back up (a minimum of u_c, where the
    # orbits born at B meet the stick-slip orbits); E: the highest one turning back down.
    inside = [f for f in fold_entries if s.u_min < f["u_c"] < s.u_max]
    lows = [f for f in inside if f["turn"] == "min"]
    highs = [f for f in inside if f["turn"] == "max"]
    points["D"] = min(lows, key=lambda f: f["u_c"]) if lows else _absent(
        "lowest fold of the periodic orbits (a minimum of u_c)",
        "the periodic branches have no turning point towards higher u_c in the range")
    points["E"] = max(highs, key=lambda f: f["u_c"]) if highs else _absent(
        "highest fold of the periodic orbits (a maximum of u_c)",
        "the periodic branches have no turning point towards lower u_c in the range")
    if not highs:
        # No turning point, but a stable stick-slip branch that could not be followed on: its
        # last orbit is where the stable vibrations end as far as the continuation knows.
        ends = [pnt for path in paths for seg in path if seg.kind == ORBIT_STICK_SLIP
                for pnt, why in ((seg.points[-1], seg.end), (seg.points[0], seg.start_reason))
                if why in ("failed", "stalled") and max(abs(m) for m in pnt.multipliers) < 1.0]
        if ends:
            last = max(ends, key=lambda q: q.y[-1])
            points["E"] = _point_entry(
                float(last.y[-1]), last.ret.omega_l[1], "end of the stable stick-slip branch",
                "the continuation of the stable stick-slip orbits stops here (the return map "
                "becomes nearly discontinuous); no fold was resolved", resolved=False,
                omega_max=last.ret.omega_l[1], omega_min=0.0, period=last.ret.period)
    grazing = []
    for path in paths:
        for seg in path:
            if seg.points and seg.points[-1].grazing and seg.end.startswith("grazing"):
                g = seg.points[-1]
                grazing.append(_point_entry(g.y[-1], g.ret.omega_l[1], "grazing",
                                            "an orbit touches omega_l = 0 with zero stick time",
                                            omega_max=g.ret.omega_l[1], omega_min=0.0,
                                            period=g.ret.period, branches=[seg.name]))
    # Label the rows.
    for key in "ABCDE":
        u = points[key].get("u_c")
        if u is None:
            continue
        hit = np.isclose(table.u_c, u, rtol=0, atol=1e-12)
        if key in "BC":
            hit &= table.kind == KIND_EQUILIBRIUM
        table.loc[hit, "label"] = key
    points.update(grazing=grazing, folds=fold_entries, hopf=hopf_entries, branches=branches)
    points["checks"] = {
        key: getattr(th, key).value for key in ("u_E", "u_h1", "u_h2", "u_g1", "u_g2",
                                                "omega_h1", "omega_h2")
    }
    points["parameters"] = params.to_dict()
    points["settings"] = s.to_dict()
    # The cost in map evaluations, not seconds: identical inputs give identical results (the
    # time is in the log and the rule's benchmark file).
    points["statistics"] = {"map_evaluations": cont.maps.evaluations,
                            "orbits": int((table.kind == KIND_PERIODIC).sum())}
    points["notes"] = notes
    log.info("%s: %d rows, %d branches, %.2f s, %d map evaluations", params.name, len(table),
             table.branch.nunique(), time.perf_counter() - started, cont.maps.evaluations)
    return Diagram(params=params, settings=s, table=table, points=points)


def _loses_stability(params: Parameters, omega_h: float) -> bool:
    """Whether the isolated equilibria are stable just below the Hopf velocity and unstable
    just above it."""
    d = 1e-6 * max(omega_h, 1e-3)
    return _max_real(params, omega_h - d) < 0.0 < _max_real(params, omega_h + d)


def _branch_at(table: pd.DataFrame, u: float) -> str:
    eq = table[(table.kind == KIND_EQUILIBRIUM) & np.isclose(table.u_c, u, atol=1e-12)]
    return str(eq.branch.iloc[0]) if len(eq) else ""


def _criticality(paths: list[list[_Segment]], u_h: float) -> str:
    """Sub- or supercritical: whether the orbits born at the Hopf point are unstable (and
    coexist with the stable equilibria) or stable; from their Floquet multipliers."""
    for path in paths:
        for seg in path:
            if seg.hopf_u != u_h or len(seg.points) < 2:
                continue
            near = seg.points[1] if seg.start == "hopf" else seg.points[-2]
            unstable = max(abs(m) for m in near.multipliers) > 1.0
            return "subcritical Hopf" if unstable else "supercritical Hopf"
    return "Hopf"


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------
_STABLE_STYLE = {True: "-", False: "--"}
#: Colours of the sets in an overlay: the base set first (cf. the greys of Figs. 10-11).
OVERLAY_COLORS = (COLORS["model"], COLORS["lower"], COLORS["upper"], COLORS["accent"],
                  COLORS["measured"])


def _runs(df: pd.DataFrame) -> list[tuple[bool, pd.DataFrame]]:
    """Consecutive rows of equal stability; neighbouring runs share their boundary row."""
    stable = df.stable.to_numpy(dtype=bool)
    out = []
    start = 0
    for i in range(1, len(df) + 1):
        if i == len(df) or stable[i] != stable[start]:
            out.append((bool(stable[start]), df.iloc[start:min(i + 1, len(df))]))
            start = i
    return out


def _branches(table: pd.DataFrame):
    for name in dict.fromkeys(table.branch):
        df = table[table.branch == name]
        if df.kind.iloc[0] != KIND_PERIODIC:
            df = df.sort_values("u_c", kind="stable")
        yield name, df


def _draw(ax, table: pd.DataFrame, *, eq_color: str, orbit_color: str, quantity: str = "omega",
          name: str = "", lw: float = 1.6) -> None:
    for _, df in _branches(table):
        periodic = df.kind.iloc[0] == KIND_PERIODIC
        if quantity == "period" and not periodic:
            continue
        color = orbit_color if periodic else eq_color
        for stable, run in _runs(df):
            style_kw = {"color": color, "linestyle": _STABLE_STYLE[stable], "linewidth": lw}
            if quantity == "period":
                ax.plot(run.u_c, run.period, **style_kw)
                continue
            ax.plot(run.u_c, run.omega_max, **style_kw)
            if periodic:
                ax.plot(run.u_c, run.omega_min, **style_kw)


def _period_axis(ax, *tables: pd.DataFrame) -> None:
    """A log scale when the periods span more than a decade (they diverge at an end of a
    stick-slip branch); a note on an empty panel."""
    periods = np.concatenate([t.period[t.kind == KIND_PERIODIC].to_numpy() for t in tables])
    periods = periods[np.isfinite(periods) & (periods > 0)]
    if periods.size == 0:
        ax.text(0.5, 0.5, "no periodic orbits", transform=ax.transAxes, ha="center",
                va="center", color=COLORS["measured"])
    elif periods.max() > 10.0 * periods.min():
        ax.set_yscale("log")


def _mark_points(ax, points: Mapping[str, Any], keys: str = "ABCDE", suffix: str = "",
                 color: str = "black", xlim: tuple[float, float] | None = None) -> None:
    for key in keys:
        entry = points.get(key) or {}
        u, w = entry.get("u_c"), entry.get("omega_l")
        if u is None or w is None or (xlim is not None and not xlim[0] <= u <= xlim[1]):
            continue
        ax.plot([u], [w], marker="o", markersize=4, color=color, linestyle="none", zorder=5)
        ax.annotate(key + suffix, (u, w), textcoords="offset points", xytext=(4, 4),
                    fontsize=8, fontweight="bold", color=color)


def _legend_handles(ax, colors: Mapping[str, str]):
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, label=lab) for lab, c in colors.items()]
    handles += [Line2D([], [], color="black", linestyle="-", label="stable"),
                Line2D([], [], color="black", linestyle="--", label="unstable")]
    return handles


def _zoom_window(points: Mapping[str, Any]) -> tuple[float, float] | None:
    us = [points.get(k, {}).get("u_c") for k in "ABD"]
    us = [u for u in us if u is not None]
    if len(us) < 2:
        return None
    lo, hi = min(us), max(us)
    pad = 0.3 * (hi - lo) + 1e-4
    return lo - pad, hi + pad


def plot_diagram(table: pd.DataFrame, points: Mapping[str, Any], title: str = "") -> Figure:
    """Fig. 9 of the paper for one parameter set: (a) the bifurcation diagram, max and min of
    ``omega_l`` over each orbit and ``omega_eq`` of the equilibria against ``u_c`` (stable
    solid, unstable dashed, points A-E marked); (b) its part around A, B and D (the paper's
    Fig. 9b); (c) the period of the orbits."""
    with style():
        fig, axes = new_figure(1, 3)
        ax_full, ax_zoom, ax_period = axes[0]
        colors = {"equilibria": COLORS["model"], "periodic orbits": COLORS["lower"]}
        for ax in (ax_full, ax_zoom):
            _draw(ax, table, eq_color=colors["equilibria"], orbit_color=colors["periodic orbits"])
            ax.set_xlabel(axis_label("input voltage $u_c$", "V"))
            ax.set_ylabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        window = _zoom_window(points)
        _mark_points(ax_full, points, keys="CE" if window is not None else "ABCDE")
        ax_full.set_title("(a) bifurcation diagram", loc="left")
        if window is not None:
            ax_zoom.set_xlim(*window)
            inside = table[(table.u_c >= window[0]) & (table.u_c <= window[1])]
            top = float(np.nanmax(inside[["omega_max"]].to_numpy())) if len(inside) else 1.0
            ax_zoom.set_ylim(-0.05 * top, 1.15 * top)
            _mark_points(ax_zoom, points, xlim=window)
        ax_zoom.set_title("(b) around A, B and D", loc="left")
        _draw(ax_period, table, eq_color=colors["equilibria"],
              orbit_color=colors["periodic orbits"], quantity="period")
        for key in "BC":
            entry = points.get(key) or {}
            if entry.get("u_c") is not None and entry.get("period") is not None:
                ax_period.plot([entry["u_c"]], [entry["period"]], "o", color="black",
                               markersize=4)
                ax_period.annotate(key, (entry["u_c"], entry["period"]),
                                   textcoords="offset points", xytext=(4, 4), fontsize=8,
                                   fontweight="bold")
        _period_axis(ax_period, table)
        ax_period.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_period.set_ylabel(axis_label("period $T$", "s"))
        ax_period.set_title("(c) period of the orbits", loc="left")
        fig.legend(handles=_legend_handles(ax_full, colors), loc="outside lower center",
                   ncols=4)
        fig.suptitle(title or f"Bifurcation diagram, parameter set "
                     f"'{points.get('parameter_set', '')}' (cf. Fig. 9)")
    return fig


def plot_overlay(diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]],
                 params: Mapping[str, Parameters], title: str = "",
                 omega_max: float = 15.0) -> Figure:
    """Figs. 10-11: (a) the lower-disc friction ``T_fl(omega_l)``, ``omega_l > 0``, of every
    set; (b) their bifurcation diagrams overlaid (E, E', E'', ... marked), (c) periods.
    The first set is the base (drawn first, in :data:`OVERLAY_COLORS` order)."""
    with style():
        fig, axes = new_figure(1, 3)
        ax_f, ax_d, ax_p = axes[0]
        omega = np.linspace(1e-6, omega_max, 600)
        colors = {}
        for i, (name, (table, points)) in enumerate(diagrams.items()):
            color = OVERLAY_COLORS[i % len(OVERLAY_COLORS)]
            colors[name] = color
            law = params[name].lower_friction
            ax_f.plot(omega, law.T_c(omega), color=color)
            _draw(ax_d, table, eq_color=color, orbit_color=color, lw=1.3)
            _draw(ax_p, table, eq_color=color, orbit_color=color, quantity="period", lw=1.3)
            _mark_points(ax_d, points, keys="E", suffix="'" * i, color=color)
        ax_f.set_xlabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax_f.set_ylabel(axis_label("friction torque $T_{fl}$", "N m"))
        ax_f.set_title("(a) friction at the lower disc", loc="left")
        ax_d.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_d.set_ylabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax_d.set_title("(b) bifurcation diagrams", loc="left")
        _period_axis(ax_p, *(table for table, _ in diagrams.values()))
        ax_p.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_p.set_ylabel(axis_label("period $T$", "s"))
        ax_p.set_title("(c) periods", loc="left")
        fig.legend(handles=_legend_handles(ax_d, colors), loc="outside lower center",
                   ncols=len(colors) + 2)
        if title:
            fig.suptitle(title)
    return fig


#: Regimes of ``experiment.csv`` drawn as equilibria ("x") and as vibrations ("o").
EXPERIMENT_EQUILIBRIUM = ("stuck", "equilibrium")
EXPERIMENT_VIBRATION = ("stick_slip", "cycle")


def plot_experiment_overlay(table: pd.DataFrame, points: Mapping[str, Any],
                            experiment: pd.DataFrame, title: str = "") -> Figure:
    """Fig. 12: the numerical diagram of a model (lines) with the experimental one (markers:
    ``x`` the mean velocity of runs at constant velocity, ``o`` the mean maxima and minima of
    vibrating runs; ``experiment.csv`` of the experiment stage); (b) the periods."""
    with style():
        fig, axes = new_figure(1, 2)
        ax_d, ax_p = axes[0]
        _draw(ax_d, table, eq_color=COLORS["model"], orbit_color=COLORS["lower"])
        _mark_points(ax_d, points, keys="CE")
        _draw(ax_p, table, eq_color=COLORS["model"], orbit_color=COLORS["lower"],
              quantity="period")
        regime = experiment["regime"].fillna("").astype(str)
        eq = experiment[regime.isin(EXPERIMENT_EQUILIBRIUM)]
        vib = experiment[regime.isin(EXPERIMENT_VIBRATION)]
        mk = {"color": COLORS["measured"], "linestyle": "none"}
        ax_d.plot(eq.u_c, eq.omega_mean, marker="x", markersize=5, label="experiment: constant "
                  "velocity", **mk)
        ax_d.plot(vib.u_c, vib.omega_max, marker="o", markersize=4, fillstyle="none",
                  label="experiment: vibration (max, min)", **mk)
        ax_d.plot(vib.u_c, vib.omega_min, marker="o", markersize=4, fillstyle="none", **mk)
        ax_p.plot(vib.u_c, vib.period, marker="o", markersize=4, fillstyle="none", **mk)
        _period_axis(ax_p, table)
        for ax in (ax_d, ax_p):
            ax.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_d.set_ylabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax_p.set_ylabel(axis_label("period $T$", "s"))
        ax_d.set_title("(a) numerical and experimental diagram", loc="left")
        ax_p.set_title("(b) periods", loc="left")
        handles = _legend_handles(ax_d, {"model: equilibria": COLORS["model"],
                                         "model: periodic orbits": COLORS["lower"]})
        handles += ax_d.get_legend_handles_labels()[0]
        fig.legend(handles=handles, loc="outside lower center", ncols=3)
        fig.suptitle(title or "Numerical and experimental bifurcation diagram (cf. Fig. 12)")
    return fig


# ---------------------------------------------------------------------------------------------
# Brute force: long simulations (the cross-check and the benchmark's baseline)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class SteadyState:
    """The steady state a simulation settles to at constant ``u_c``.

    ``regime``: ``stuck`` (both discs at rest: the equilibrium set), ``equilibrium``,
    ``stick_slip`` (a cycle with a stick phase of the lower disc), ``cycle`` (without), or ``""``
    (not settled within ``t_max``). ``omega_mean`` [rad/s] over the last cycle (or the last
    chunk's second half);
    ``omega_max``, ``omega_min`` [rad/s] and ``period`` [s] of the last cycle (NaN for
    equilibria); ``t_simulated`` [s]; ``final_state`` where the simulation stopped; for
    stick-slip ``breakaway_state``, the state at the last forward break-away (``omega_u``
    interpolated between samples), a start of fixed phase on the cycle.
    """

    u_c: float
    regime: str
    omega_mean: float
    omega_max: float
    omega_min: float
    period: float
    t_simulated: float
    final_state: State
    breakaway_state: State | None = None


def _peak(t: FloatArray, x: FloatArray, i: int) -> float:
    """Maximum of ``x`` near sample ``i`` by a parabola through three samples."""
    if i <= 0 or i >= x.size - 1:
        return float(x[i])
    a, b, c = x[i - 1], x[i], x[i + 1]
    den = a - 2 * b + c
    if den >= 0:
        return float(b)
    return float(b - 0.125 * (c - a) ** 2 / den)


def steady_state(params: Parameters, u_c: float, initial: State | None = None, *,
                 method: str = "dop853", rtol: float = 1e-10, atol: float = 1e-13,
                 tol: float = 1e-6, t_chunk: float = 60.0, t_max: float = 3000.0,
                 sample_dt: float = 1e-3, lower: FrictionLaw | None = None) -> SteadyState:
    """Simulate at ``u_c`` (from ``initial``, default rest) in chunks of at least ``t_chunk``
    seconds, each from the last state, until the steady state is reached: a cycle whose last
    two periods and maxima of ``omega_l`` agree to ``tol`` (relative), or a constant velocity
    (spread of ``omega_l`` below ``tol * max(1, |omega_l|)`` over the chunk's second half).
    ``method`` is passed to :func:`stickslip.simulate.simulate` (``"solve_ivp"`` for the
    benchmark's baseline); extrema come from samples every ``sample_dt`` seconds refined by
    parabolas. ``lower`` replaces the parameter set's lower-disc law (one with internal states
    too: they are carried from chunk to chunk)."""
    state = initial or State()
    total = 0.0
    chunk = t_chunk
    last_t_cycle = math.nan
    while total < t_max:
        t = np.arange(0.0, chunk + 0.5 * sample_dt, sample_dt)
        res = simulate(params, u_c, t, initial=state, rtol=rtol, atol=atol, method=method,
                       lower=lower)
        total += chunk
        state = res.final_state
        state = State(alpha=state.alpha, omega_u=state.omega_u, omega_l=state.omega_l,
                      mode_u=state.mode_u, mode_l=state.mode_l, z_l=state.z_l)
        wl = res.omega_l
        sw = res.switches
        lower_sw = sw[sw.disc == "lower"]
        breaks = lower_sw[(lower_sw.from_mode == 0) & (lower_sw.to_mode == 1)].t.to_numpy()
        half = t >= 0.5 * chunk
        if len(breaks) in (1, 2):  # stick-slip with a period too long for the chunk
            chunk = max(chunk, 4.0 * float(breaks[-1] - (breaks[0] if len(breaks) == 2 else 0)))
            continue
        if not len(lower_sw) and (res.mode_l[half] == 0).all():
            # The equilibrium set once the upper disc has stopped (or creeps to a stop).
            wu = res.omega_u[half]
            if np.max(np.abs(wu)) <= tol or (res.mode_u[half] == 0).all():
                return SteadyState(u_c, "stuck", 0.0, math.nan, math.nan, math.nan, total,
                                   state)
            continue  # the string still winds up
        if len(breaks) >= 3:
            periods = np.diff(breaks)
            maxima = [_peak(t, wl, int(np.argmax(np.where((t >= a) & (t <= b), wl, -np.inf))))
                      for a, b in zip(breaks[:-1], breaks[1:], strict=True)]
            if (abs(periods[-1] - periods[-2]) <= tol * periods[-1]
                    and abs(maxima[-1] - maxima[-2]) <= tol * abs(maxima[-1])):
                cycle = (t >= breaks[-2]) & (t < breaks[-1])
                w_b = float(np.interp(breaks[-1], t, res.omega_u))
                law = lower or params.lower_friction
                at_break = State(alpha=(params.c_theta * w_b - law.static_limits()[1])
                                 / params.k_theta, omega_u=w_b, omega_l=0.0)
                return SteadyState(u_c, "stick_slip", float(wl[cycle].mean()), maxima[-1], 0.0,
                                   float(periods[-1]), total, state, at_break)
            chunk = max(t_chunk, 6.0 * float(periods[-1]))
            continue
        if len(breaks) < 2 and not len(lower_sw) and (res.mode_l[half] != 0).all():
            spread = float(np.ptp(wl[half]))
            if spread <= tol * max(1.0, abs(float(wl[-1]))):
                mean = float(wl[half].mean())
                return SteadyState(u_c, "equilibrium", mean, mean, mean, math.nan, total,
                                   state)
            # A cycle without stick: successive maxima of omega_l.
            d = np.diff(wl)
            idx = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0)) + 1
            if idx.size >= 3:
                times = t[idx]
                periods = np.diff(times)
                maxima = [_peak(t, wl, i) for i in idx]
                minima = -np.array([_peak(t, -wl, int(a + np.argmin(wl[a:b])))
                                    for a, b in zip(idx[:-1], idx[1:], strict=True)])
                if (abs(periods[-1] - periods[-2]) <= 10 * tol * periods[-1] + 2 * sample_dt
                        and abs(maxima[-1] - maxima[-2]) <= tol * abs(maxima[-1])
                        and abs(maxima[-1] - minima[-1]) > 1e3 * tol):
                    cycle = (t >= times[-2]) & (t < times[-1])
                    return SteadyState(u_c, "cycle", float(wl[cycle].mean()), maxima[-1],
                                       float(minima[-1]), float(periods[-1]), total, state)
                if not math.isnan(last_t_cycle):
                    chunk = max(t_chunk, 6.0 * float(periods[-1]))
                last_t_cycle = float(periods[-1])
    return SteadyState(u_c, "", math.nan, math.nan, math.nan, math.nan, total, state)


def brute_force_sweep(params: Parameters, u_values: Sequence[float], *, start: str = "previous",
                      initial: State | None = None, **options: Any) -> pd.DataFrame:
    """:func:`steady_state` at each ``u_values`` in the given order, each run from rest
    (``start="rest"``) or from where the previous run ended (``"previous"``: a quasi-static
    sweep; the first run from ``initial`` or rest). Columns ``u_c, regime, omega_mean,
    omega_max, omega_min, period, t_simulated``."""
    if start not in ("previous", "rest"):
        raise ValueError(f"start must be 'previous' or 'rest', got {start!r}")
    rows = []
    state = initial
    for u in u_values:
        ss = steady_state(params, float(u), state if start == "previous" else None, **options)
        state = ss.final_state
        rows.append({"u_c": ss.u_c, "regime": ss.regime, "omega_mean": ss.omega_mean,
                     "omega_max": ss.omega_max, "omega_min": ss.omega_min, "period": ss.period,
                     "t_simulated": ss.t_simulated})
    return pd.DataFrame(rows)


def brute_force_fold(params: Parameters, u_low: float, u_high: float, *, width: float = 1e-4,
                     initial: State | None = None, **options: Any) -> tuple[float, float]:
    """Where the stick-slip cycle of a quasi-static up-sweep disappears (point E): an up-sweep
    from ``u_low`` (stick-slip there, from ``initial`` or rest) with adaptive steps, each trial
    from the last cycle's break-away (``omega_l = 0``, ``T_req = T_sl``, a fixed phase): a step
    that loses the cycle is halved, one that keeps it is taken and grown by 1.5, until the step
    is below ``width`` [V]. Returns ``(u_s, u_f)``: the highest voltage with the cycle and the
    lowest failed trial above it. Near a fold the cycle's basin shrinks, so ``u_f`` bounds E
    only heuristically; ``u_s <= E`` holds. ``options`` go to :func:`steady_state`."""
    low = steady_state(params, u_low, initial, **options)
    if low.regime != "stick_slip":
        raise ValueError(f"no stick-slip cycle at u_low = {u_low} V (regime {low.regime!r})")
    u, failed = u_low, u_high
    step = 0.25 * (u_high - u_low)
    while step >= width:
        trial_u = min(u + step, failed)
        if trial_u - u < width:
            break
        trial = steady_state(params, trial_u, low.breakaway_state, **options)
        if trial.regime == "stick_slip":
            u, low = trial_u, trial
            step *= 1.5
        else:
            failed = trial_u
            step = 0.5 * (trial_u - u)
    return u, failed


# ---------------------------------------------------------------------------------------------
# Friction variants (Section 4.3) from the config, and helpers for the workflow
# ---------------------------------------------------------------------------------------------
def workflow_variants(block: Mapping[str, Any] | None, parameter_sets: Mapping[str, Any]
                      ) -> dict[str, dict[str, Any]]:
    """The friction variants of the config block ``continuation.friction_variants``
    (``{group: {base, title, variants: {name: overrides}}}``), flattened: ``{name: {group,
    base, base_spec, base_files, overrides}}``. ``base`` must be one of the config's parameter
    sets; variant names must be unique (they are path components)."""
    from .model import PARAMETER_SETS as BUILTIN

    out: dict[str, dict[str, Any]] = {}
    for group, entry in dict((block or {}).get("friction_variants") or {}).items():
        base = entry.get("base")
        if base not in parameter_sets:
            raise ValueError(f"config: continuation.friction_variants.{group}.base = {base!r} "
                             f"is not one of the parameter sets {sorted(parameter_sets)}")
        spec = parameter_sets[base]
        files = [spec] if isinstance(spec, str) and spec not in BUILTIN else []
        for name, overrides in dict(entry.get("variants") or {}).items():
            bad = set(overrides) - set(LOWER_FRICTION_KEYS)
            if bad:
                raise ValueError(f"config: continuation.friction_variants.{group}.variants."
                                 f"{name}: {sorted(bad)} are not lower-friction parameters "
                                 f"{list(LOWER_FRICTION_KEYS)}")
            if name in out or name in parameter_sets:
                raise ValueError(f"config: friction variant name {name!r} is used twice (also "
                                 "parameter set names are taken)")
            out[name] = {"group": group, "base": base, "base_spec": spec, "base_files": files,
                         "overrides": dict(overrides)}
    return out


def variant_groups(block: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """``{group: {base, title, variants: [names]}}`` of the config block."""
    return {group: {"base": entry["base"], "title": entry.get("title", group),
                    "variants": list(entry.get("variants") or {})}
            for group, entry in dict((block or {}).get("friction_variants") or {}).items()}


def lookup(table: Mapping[str, Mapping[str, Any]], key: str, wildcard: str = "variant"
           ) -> Callable[[Any], Any]:
    """A Snakemake input/params function: ``wildcards -> table[wildcards.<wildcard>][key]``."""
    import copy

    def get(wildcards: Any) -> Any:
        return copy.deepcopy(table[getattr(wildcards, wildcard)][key])

    return get


def run_continuation(spec: Any, name: str, settings: Mapping[str, Any] | None,
                     overrides: Mapping[str, float] | None = None) -> tuple[Diagram, Figure]:
    """Resolve a parameter set (:func:`stickslip.model.parameter_set`; with ``overrides`` a
    friction variant of it), compute its diagram and draw it (what the workflow's
    ``continue_orbits`` rules run)."""
    from .model import parameter_set

    params = parameter_set(spec, name=name)
    if overrides:
        params = friction_variant(params, overrides, name)
    diagram = bifurcation_diagram(params, ContinuationSettings.from_mapping(settings))
    return diagram, plot_diagram(diagram.table, diagram.points)


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------
def points_table(points: Mapping[str, Any]) -> pd.DataFrame:
    """The labelled points A-E and the grazing orbits of one diagram."""
    rows = []
    for key in "ABCDE":
        e = points.get(key) or {}
        rows.append({"point": key, "type": e.get("type") or "absent",
                     "u_c [V]": e.get("u_c"), "omega_l [rad/s]": e.get("omega_l"),
                     "period [s]": e.get("period"),
                     "note": e.get("absent_reason") or e.get("description", "")})
    for g in points.get("grazing", []):
        rows.append({"point": "grazing", "type": "grazing orbit", "u_c [V]": g["u_c"],
                     "omega_l [rad/s]": g["omega_l"], "period [s]": g.get("period"),
                     "note": "end of branch " + ", ".join(g.get("branches", []))})
    return pd.DataFrame(rows)


def branches_table(table: pd.DataFrame, points: Mapping[str, Any]) -> pd.DataFrame:
    rows = []
    info = points.get("branches", {})
    for name, df in _branches(table):
        extra = info.get(name, {})
        rows.append({"branch": name, "kind": df.kind.iloc[0],
                     "orbit": df.orbit.iloc[0] if df.kind.iloc[0] == KIND_PERIODIC else "",
                     "u_c from [V]": float(df.u_c.min()), "u_c to [V]": float(df.u_c.max()),
                     "rows": len(df), "stable": "yes" if df.stable.all() else (
                         "no" if not df.stable.any() else "partly"),
                     "max |multiplier|": float(df.max_abs_multiplier.max())
                     if df.kind.iloc[0] == KIND_PERIODIC else math.nan,
                     "started at": extra.get("start", ""), "ended at": extra.get("end", "")})
    return pd.DataFrame(rows)


def summary_table(diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]]
                  ) -> pd.DataFrame:
    """One row per set: the voltages of A-E, the check of B and C against the criterion
    (10)-(11) of :mod:`stickslip.thresholds`, u_g2, cost (map evaluations)."""
    rows = []
    for name, (_, pts) in diagrams.items():
        checks = pts.get("checks", {})
        row: dict[str, Any] = {"set": name}
        for key in "ABCDE":
            row[f"{key} [V]"] = (pts.get(key) or {}).get("u_c")
        for key, ref in (("B", "u_h1"), ("C", "u_h2")):
            u, r = row[f"{key} [V]"], checks.get(ref)
            row[f"|{key} - {ref}| [V]"] = abs(u - r) if u is not None and r is not None else None
        row["u_g2 [V]"] = checks.get("u_g2")
        stats = pts.get("statistics", {})
        row["orbits"] = stats.get("orbits")
        row["map evaluations"] = stats.get("map_evaluations")
        rows.append(row)
    return pd.DataFrame(rows)


def amplitude_at(table: pd.DataFrame, u: float) -> float | None:
    """Largest ``omega_max`` of the stable orbits at ``u`` (linear interpolation along each
    stable periodic branch); None if there is none."""
    best = None
    for _, df in _branches(table[table.kind == KIND_PERIODIC]):
        for stable, run in _runs(df):
            if not stable or len(run) < 2:
                continue
            us, ws = run.u_c.to_numpy(), run.omega_max.to_numpy()
            for a in range(len(us) - 1):
                lo, hi = sorted((us[a], us[a + 1]))
                if lo <= u <= hi and hi > lo:
                    w = ws[a] + (ws[a + 1] - ws[a]) * (u - us[a]) / (us[a + 1] - us[a])
                    best = w if best is None else max(best, w)
    return best


def variants_table(group: Mapping[str, Any],
                   diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]],
                   voltages: Sequence[float]) -> pd.DataFrame:
    """Per set of a variant group (base first): E, the amplitude of the stable orbits at
    ``voltages`` and u_g2 -- the quantities whose ordering Section 4.3 discusses."""
    rows = []
    for name in [group["base"], *group["variants"]]:
        table, pts = diagrams[name]
        row: dict[str, Any] = {"set": name, "E [V]": (pts.get("E") or {}).get("u_c")}
        for u in voltages:
            row[f"omega_max at {u:g} V [rad/s]"] = amplitude_at(table, u)
        row["u_g2 [V]"] = pts.get("checks", {}).get("u_g2")
        rows.append(row)
    return pd.DataFrame(rows)


def same_order(df: pd.DataFrame) -> bool:
    """Whether every numeric column of :func:`variants_table` orders the sets the same way."""
    cols = [c for c in df.columns if c != "set"]
    values = df[cols].to_numpy(dtype=float)
    if np.isnan(values).any():
        return False
    orders = {tuple(np.argsort(values[:, j], kind="stable")) for j in range(values.shape[1])}
    return len(orders) == 1


def report_section(
    diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]],
    figures: Mapping[str, Figure | bytes | str | Path],
    *,
    variants: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]] | None = None,
    groups: Mapping[str, Mapping[str, Any]] | None = None,
    amplitude_voltages: Sequence[float] = (1.0, 3.0),
    conditions: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any], pd.DataFrame | None]]
    | None = None,
) -> Section:
    """The report's "Bifurcation analysis" section.

    ``diagrams``: ``{set: (table, points)}`` of the config's parameter sets (as read by
    :func:`load_diagram`), ``figures``: their Fig. 9 figures; ``variants`` and ``groups``: the
    friction variants' diagrams and ``{group: {base, title, variants}}`` (Figs. 10-11, drawn
    here); ``conditions``: ``{condition: (table, points, experiment or None)}`` for the
    identified models, overlaid with the experimental diagram (Fig. 12).
    """
    variants = dict(variants or {})
    groups = dict(groups or {})
    blocks = [
        paragraph(
            "Equilibria and periodic orbits of model (1)-(4) followed in the constant input "
            "voltage u_c (Sections 4.2-4.3 of the paper). Orbits are computed by shooting on "
            "the exact non-smooth flow: a stick-slip orbit is a fixed point of the "
            "one-dimensional map from one break-away of the lower disc to the next, an orbit "
            "without stick a fixed point of the Poincare map at the minimum of omega_l; both "
            "are followed by pseudo-arclength continuation, through the folds and the grazing "
            "orbits (touching omega_l = 0) where the two families meet. Floquet multipliers "
            "are the eigenvalues of these maps' Jacobians (finite differences of the exact "
            "event-driven flow, which include the saltation at every mode switch). Stable "
            "branches solid, unstable dashed."
        ),
        html_table(summary_table({**diagrams, **variants}),
                   caption="Labelled points of Fig. 9 per parameter set: A = u_E (eq. 7), B "
                   "and C Hopf points (checked against u_h1, u_h2 of criterion (10)-(11)), D "
                   "and E the lowest and highest fold of the periodic orbits; u_g2 (eq. 17) "
                   "bounds E from above.", float_format="{:.6g}"),
    ]
    subsections = []
    for name, (table, pts) in diagrams.items():
        sub = [figure_html(figures[name],
                           caption=f"Bifurcation diagram of parameter set '{name}' (cf. Fig. "
                           "9): max and min of omega_l over the orbits and omega_eq of the "
                           "equilibria; (b) around A, B and D; (c) periods.",
                           alt=f"bifurcation diagram, {name}"),
               html_table(points_table(pts), caption="Labelled points",
                          float_format="{:.7g}"),
               details("Branches", html_table(branches_table(table, pts)))]
        if pts.get("notes"):
            sub.append(paragraph("Notes: " + "; ".join(pts["notes"])))
        subsections.append(Section(title=f"Parameter set: {name}", blocks=tuple(sub),
                                   anchor=f"continuation-{name}"))
    if groups:
        from .model import Parameters as _P

        sub_blocks = [paragraph(
            "Section 4.3: the friction at the lower disc changed on a base set, the rest of "
            "the model kept. The paper concludes that lower negative damping and higher "
            "viscous friction move the fold E to lower voltages and lower the amplitude of "
            "the stick-slip vibrations, and that u_g2 orders the sets the same way.")]
        every = {**diagrams, **variants}
        for group, entry in groups.items():
            names = [entry["base"], *entry["variants"]]
            sets = {n: every[n] for n in names}
            params = {n: _P.from_dict(every[n][1]["parameters"], name=n) for n in names}
            fig = plot_overlay(sets, params, title=f"{entry.get('title', group)}: "
                               + ", ".join(f"{n}" for n in names))
            df = variants_table(entry, every, amplitude_voltages)
            ordered = same_order(df)
            sub_blocks += [
                figure_html(fig, caption=f"{entry.get('title', group)}: (a) friction at the "
                            "lower disc, (b) bifurcation diagrams (E of each set marked), "
                            "(c) periods. Colours in the order of the table.",
                            alt=f"friction variants {group}"),
                html_table(df, caption=f"{entry.get('title', group)}: fold E, amplitude of "
                           "the stable orbits, u_g2", float_format="{:.5g}"),
                paragraph(f"E, the amplitudes and u_g2 order the sets "
                          f"{'the same way, as the paper concludes' if ordered else 'differently'}"
                          "."),
            ]
        subsections.append(Section(title="Friction variants (Section 4.3)",
                                   blocks=tuple(sub_blocks), anchor="continuation-variants"))
    for cond, (table, pts, experiment) in dict(conditions or {}).items():
        sub = []
        if experiment is not None:
            sub.append(figure_html(plot_experiment_overlay(table, pts, experiment,
                                                           title=f"Condition {cond}: "
                                                           "identified model and experiment"),
                                   caption="Numerical diagram of the identified model (lines) "
                                   "and the experimental one (x: constant velocity, o: max and "
                                   "min of vibrations), cf. Fig. 12.", alt=f"Fig. 12, {cond}"))
        else:
            sub.append(figure_html(plot_diagram(table, pts), alt=f"diagram, {cond}"))
        sub.append(html_table(points_table(pts), caption="Labelled points",
                              float_format="{:.7g}"))
        subsections.append(Section(title=f"Condition: {cond}", blocks=tuple(sub),
                                   anchor=f"continuation-condition-{cond}"))
    return Section(title="Bifurcation analysis", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="continuation")
