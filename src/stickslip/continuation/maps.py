"""The section Sigma, the two return maps of model (1)-(4) on it, and their fixed-point equations.

Sections
--------
Every orbit is represented by one point of the surface ``Sigma`` where ``omega_l`` has a local
minimum, ``J_A d(omega_l)/dt = T_req,l(x) - T_fl(omega_l) = 0`` with ``omega_l`` slipping
forwards, i.e. (``c = c_theta``)::

    alpha = (c (omega_u - m) - T_fl(m)) / k_theta,     omega_l = m >= 0,  omega_u = w,

coordinatised by ``(w, m)``. At ``m = 0`` this is the lower disc's **break-away set**
``T_req,l = T_cl(0+)``: a stick phase ends on it, wherever it began, because during a stick
``omega_l = 0`` and the whole state moves on a known set. So a stick-slip orbit is a fixed point
of the one-dimensional *break-away map* ``w -> P_s(w; u_c)`` (from one forward break-away to the
next, through the slip arc and the stick phase), and a slip orbit a fixed point of the
two-dimensional Poincare map ``(w, m) -> P(w, m; u_c)`` on ``Sigma``. A grazing orbit is a slip
orbit with ``m = 0``: the two families share the point ``(w, 0)``.

Friction states
---------------
A lower law with internal states that act (``periodic_states()``: a memory's lagged velocity
``v_f`` or LuGre-type state ``m_s``, a dwell-time stiction's rise ``z_d``) adds them to the
section's coordinates: the break-away set becomes a surface ``T_req,l = T_cl(0+; z)``, on which
``alpha`` follows from ``(w, z)``, and ``Sigma`` is coordinatised by ``(w, m, z)``. During a
stick the states keep evolving (a memory decays, a dwell rises), so the stick phase no longer
collapses them: the break-away map keeps its dimension ``1 + len(z)`` and its multipliers are
the eigenvalues of its Jacobian in ``(w, z)``. A state that a break-away resets (a LuGre-type
memory starts from the static level) is such an unknown too, with the trivial multiplier 0;
its stick-slip family ends where the landing grazes, as no slip family (without the reset)
carries on from there. A law whose orbits cannot be periodic in the state (friction depending
on the angle) is refused with ``NotImplementedError``.

Maps
----
Both maps are flows of the exact event-driven simulator (:func:`stickslip.simulate.flow`):
``P_s`` stops at the next forward break-away (a mode switch located to machine precision), ``P``
at the next upward crossing of ``Sigma`` (located on the dense output). ``P`` is evaluated with
the lower disc *held* in forward slip (its friction continued smoothly through ``omega_l = 0``):
for orbits with ``min omega_l > 0`` this is the true flow, and it extends the slip family
smoothly to ``m < 0``, so that the grazing orbit is an ordinary regular solution of
``P(w, 0; u) = (w, 0)`` instead of a corner. The maps are integrated with a step limit
(``max_step``) that keeps DOP853 inside its stability region during long stick phases; without
it the maps are noisy at ~1e-7 (see :mod:`stickslip.simulate`) and their differences
meaningless.

Fixed-point equations and Floquet multipliers
---------------------------------------------
:class:`StickSlipSystem` is ``G(w, u) = P_s(w; u) - w = 0``, :class:`SlipSystem`
``F(w, m, u) = P(w, m; u) - (w, m) = 0``; each gives its residual, its Jacobian by forward
finite differences (relative step ``fd_step``) and the Floquet multipliers. The map is the exact
composition of the smooth flows of the modes *and* the switching conditions, so its Jacobian
equals the monodromy matrix with the saltation matrices at every mode switch, restricted to the
section -- which is what the saltation approach computes, without deriving and integrating the
variational equations of each mode. It is cheap because the maps are low-dimensional: for a
stick-slip orbit the monodromy matrix has the trivial multiplier 1, the multiplier 0 (the stick
phase collapses ``omega_l`` and hence one direction) and one nontrivial multiplier ``dP_s/dw``;
one extra flow gives it. For a slip orbit the two nontrivial multipliers are the eigenvalues of
the 2x2 Jacobian of ``P`` (two extra flows). The same Jacobians serve the corrector
(:mod:`stickslip.continuation.following`), so the multipliers cost nothing extra. With the
integration tolerance ``rtol`` the differences are accurate to about ``rtol / fd_step`` (1e-5
with the defaults), far below what stability decisions need except exactly at a fold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model import Parameters
from ..results import ORBIT_SLIP, ORBIT_STICK_SLIP
from ..simulate import PoincareSection, State, flow, stable_max_step
from .settings import ContinuationSettings

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class MapReturn:
    """One evaluation of a return map from ``(w, m)`` at ``u``."""

    w: float  # omega_u at the return [rad/s]
    m: float  # omega_l at the return (0 after a break-away) [rad/s]
    period: float  # return time [s]
    stuck: bool  # the return is a forward break-away (a stick phase on the way)
    ok: bool  # a return happened before t_return_max
    stick_time: float  # time the lower disc stuck [s]
    omega_l: tuple[float, float]  # (min, max) on the way
    omega_u: tuple[float, float]
    z: tuple[float, ...] = ()  # the lower law's acting friction states at the return


#: Sigma: the local minima of omega_l.
_SECTION = PoincareSection.minimum("omega_l")


def followed_states(params: Parameters) -> tuple[int, ...]:
    """The lower law's internal states that act (indices into its ``z``: ``periodic_states``);
    ``NotImplementedError`` for a law whose orbits are not periodic in the state."""
    law = params.lower_friction
    try:
        return law.periodic_states() if law.n_states else ()
    except ValueError as err:
        raise NotImplementedError(f"no periodic orbits to follow: {err}") from None


class ReturnMaps:
    """The break-away map P_s and the Poincare map P on Sigma of one parameter set (module
    docstring); counts its evaluations (the cost of a diagram, ``points.json``)."""

    def __init__(self, params: Parameters, settings: ContinuationSettings) -> None:
        self.params = params
        self.settings = settings
        self.law = params.lower_friction
        #: The law's internal states that act (indices into its ``z``): unknowns of the
        #: section besides ``(w, m)``.
        self.states: tuple[int, ...] = followed_states(params)
        self.evaluations = 0
        self.max_step = settings.max_step or stable_max_step(params)

    def friction_states(self, z: npt.ArrayLike) -> tuple[float, ...]:
        """The law's whole state vector with the acting ``states`` set to ``z`` (the others
        at rest); ``()`` for a law without states."""
        full = np.zeros(self.law.n_states)
        full[list(self.states)] = z
        return tuple(float(v) for v in full)

    def steady(self, omega: float) -> tuple[float, ...]:
        """The acting states in steady slip at ``omega`` (an equilibrium's)."""
        if not self.states:
            return ()
        return tuple(float(self.law.steady_states(omega)[i]) for i in self.states)

    def acting(self, state: State) -> tuple[float, ...]:
        """The acting states of ``state``."""
        return tuple(state.z_l[i] for i in self.states)

    def start(self, w: float, m: float, z: npt.ArrayLike = (), breakaway: bool = False
              ) -> State:
        """The point ``(w, m, z)`` of Sigma, lower disc slipping forwards; ``breakaway``: just
        broken away (``m = 0``), the states as a break-away leaves them (a LuGre-type memory
        at the static level, whatever ``z`` says: its unknown then has the trivial
        multiplier 0)."""
        p = self.params
        k, c = p.k_theta, p.c_theta
        z_l = self.friction_states(z)
        if breakaway and z_l:
            z_l = self.law.at_breakaway(z_l)
        if m == 0.0:
            # The break-away set: T_req,l = T_cl(0+) of the states (a memory's lagged
            # velocity, the dwell's rise) at the break-away.
            hi = float(self.law.static_limits(0.0, z_l or None)[1])
            alpha = (c * w - hi) / k
            # Make sure the kernel sees T_req >= T_cl(0+): the disc starts slipping, not stuck.
            for _ in range(8):
                if -(k * alpha + c * (0.0 - w)) >= hi:
                    break
                alpha = np.nextafter(alpha, -np.inf)
        else:
            alpha = (c * (w - m) - float(self.law.slip_torque(m, 1, 0.0, z_l or None))) / k
        return State(alpha=float(alpha), omega_u=float(w), omega_l=float(m), z_l=z_l, mode_l=1)

    def _flow(self, w: float, m: float, z: npt.ArrayLike, u: float, t_skip: float,
              virtual: bool, gate: float) -> MapReturn:
        """One return: flows on past minima of omega_l above ``gate`` (local minima of the
        slip phase that are not the orbit's lowest point: an orbit of a sharp Stribeck curve
        may wiggle)."""
        self.evaluations += 1
        s = self.settings
        state, t0, skip = self.start(w, m, z, breakaway=not virtual and m == 0.0), 0.0, t_skip
        stick, lo, hi, lo_u, hi_u = 0.0, math.inf, -math.inf, math.inf, -math.inf
        while True:
            r = flow(self.params, u, state, t0=t0, t_end=s.t_return_max,
                     stop_switch=None if virtual else ("lower", 0, 1), section=_SECTION,
                     t_skip=skip, hold=("lower",) if virtual else (), rtol=s.rtol,
                     atol=s.atol, max_step=self.max_step)
            stick += r.stick_time("lower")
            lo, hi = min(lo, r.extrema["omega_l"][0]), max(hi, r.extrema["omega_l"][1])
            lo_u = min(lo_u, r.extrema["omega_u"][0])
            hi_u = max(hi_u, r.extrema["omega_u"][1])
            if r.stopped_by != "section" or r.state.omega_l <= gate:
                break
            state, t0, skip = r.state, r.t, 1e-3 * max(t_skip, 1.0)
        stuck = r.stopped_by == "switch"
        return MapReturn(
            w=r.state.omega_u, m=0.0 if stuck else r.state.omega_l, period=r.t, stuck=stuck,
            ok=r.success and r.stopped_by != "t_end", stick_time=stick, omega_l=(lo, hi),
            omega_u=(lo_u, hi_u), z=self.acting(r.state),
        )

    def breakaway(self, w: float, u: float, t_skip: float, gate: float = math.inf,
                  z: npt.ArrayLike = ()) -> MapReturn:
        """P_s: from the break-away set (friction states ``z``) to the next forward break-away
        (or a return to Sigma at a minimum of omega_l below ``gate`` without a stick,
        ``stuck = False``)."""
        return self._flow(w, 0.0, z, u, t_skip, virtual=False, gate=gate)

    def poincare(self, w: float, m: float, u: float, t_skip: float, gate: float = math.inf,
                 z: npt.ArrayLike = ()) -> MapReturn:
        """P with the lower disc held in forward slip (the true flow while omega_l > 0); the
        return is the next minimum of omega_l below ``gate``."""
        return self._flow(w, m, z, u, t_skip, virtual=True, gate=gate)


def section_state(params: Parameters, omega_u: float, omega_l: float,
                  z: npt.ArrayLike = ()) -> State:
    """The state of ``Sigma`` with ``omega_u``, ``omega_l >= 0`` and the acting friction states
    ``z`` (columns ``section_omega_u``, ``section_omega_l`` and ``section_<state>`` of
    ``continuation.csv``), lower disc slipping forwards: from it one period of the orbit is a
    flow to the next forward break-away (stick-slip orbits) or the next minimum of
    ``omega_l``."""
    return ReturnMaps(params, ContinuationSettings()).start(float(omega_u), float(omega_l), z,
                                                           breakaway=omega_l == 0.0)


# ---------------------------------------------------------------------------------------------
# The two fixed-point systems
# ---------------------------------------------------------------------------------------------
class FixedPointSystem:
    """What the two systems share: the maps, and the ``gate``: returns at minima of omega_l
    above it are passed by (set by ``near`` from an orbit nearby).

    A system has a ``kind`` (of orbit), ``dim`` unknowns ``y`` (``y[U]``, the last, is u_c;
    before it the acting friction states ``z``, ``y[Z]``), and gives ``residual(y, t_skip)``,
    ``jacobian(y, F0, t_skip)`` and ``multipliers(J)``.
    """

    kind: str
    #: Unknowns of the orbit on the section before the friction states.
    n_section: int

    def __init__(self, maps: ReturnMaps) -> None:
        self.maps = maps
        self.gate = math.inf
        self.dim = self.n_section + len(maps.states) + 1
        self.U = self.dim - 1
        self.Z = slice(self.n_section, self.U)

    def _jacobian(self, y: FloatArray, F0: FloatArray, t_skip: float, backward: bool
                  ) -> FloatArray | None:
        """``dF/dy`` by forward differences from ``F0 = F(y)`` (``backward``: a column whose
        forward neighbour has no return is taken backwards); None if a neighbour fails."""
        h = self.maps.settings.fd_step
        J = np.empty((self.dim - 1, self.dim))
        for i in range(self.dim):
            d = h * max(1.0, abs(y[i]))
            for sign in (1.0, -1.0) if backward else (1.0,):
                yy = y.copy()
                yy[i] += sign * d
                F, _ = self.residual(yy, t_skip)
                if F is not None:
                    J[:, i] = sign * (F - F0) / d
                    break
            else:
                return None
        return J

    def multipliers(self, J: FloatArray) -> tuple[complex, ...]:
        """The nontrivial Floquet multipliers, the eigenvalues of ``dP/d(section)``, largest
        modulus first."""
        ev = np.linalg.eigvals(J[:, :self.U] + np.eye(self.U))
        return tuple(complex(v) for v in sorted(ev, key=lambda z: -abs(z)))


class StickSlipSystem(FixedPointSystem):
    """``G(w, z, u) = P_s(w, z; u) - (w, z) = 0``; unknowns ``y = (w, z..., u)``.

    For the paper's laws ``z`` is empty and the one nontrivial multiplier is ``dP_s/dw`` (the
    trivial 1 and the 0 of the stick phase left out); a law's friction states add theirs."""

    kind = ORBIT_STICK_SLIP
    n_section = 1

    def near(self, ret: MapReturn) -> None:
        """Set the gate from an orbit nearby: only a minimum in the lowest quarter of it
        counts as a return without stick (an arc that just misses omega_l = 0)."""
        self.gate = 0.25 * ret.omega_l[1]

    def residual(self, y: FloatArray, t_skip: float) -> tuple[FloatArray | None, MapReturn]:
        """``G(y)``, or None if the return is not a break-away; and the return."""
        r = self.maps.breakaway(y[0], y[self.U], t_skip, self.gate, y[self.Z])
        if not (r.ok and r.stuck):
            return None, r
        return np.array([r.w - y[0], *np.subtract(r.z, y[self.Z])]), r

    def jacobian(self, y: FloatArray, F0: FloatArray, t_skip: float) -> FloatArray | None:
        """``dG/dy`` by finite differences from ``F0 = G(y)``, backwards where the forward
        neighbour does not stick; None if neither does."""
        return self._jacobian(y, F0, t_skip, backward=True)


class SlipSystem(FixedPointSystem):
    """``F(w, m, z, u) = P(w, m, z; u) - (w, m, z) = 0``; unknowns ``y = (w, m, z..., u)``."""

    kind = ORBIT_SLIP
    n_section = 2

    def near(self, ret: MapReturn) -> None:
        """Set the gate from an orbit nearby: the return is the next minimum of omega_l in
        its lower half."""
        self.gate = 0.5 * (ret.omega_l[0] + ret.omega_l[1])

    def residual(self, y: FloatArray, t_skip: float) -> tuple[FloatArray | None, MapReturn]:
        """``F(y)``, or None if there is no return; and the return."""
        r = self.maps.poincare(y[0], y[1], y[self.U], t_skip, self.gate, y[self.Z])
        if not r.ok:
            return None, r
        return np.array([r.w - y[0], r.m - y[1], *np.subtract(r.z, y[self.Z])]), r

    def jacobian(self, y: FloatArray, F0: FloatArray, t_skip: float) -> FloatArray | None:
        """``dF/dy`` by forward differences from ``F0 = F(y)``; None if a neighbour has no
        return."""
        return self._jacobian(y, F0, t_skip, backward=False)


@dataclass(frozen=True, slots=True)
class Shooting:
    """The return maps of one parameter set and their two fixed-point systems: what the path
    follower and the starts of branches work on."""

    maps: ReturnMaps
    stick: StickSlipSystem
    slip: SlipSystem

    @classmethod
    def of(cls, params: Parameters, settings: ContinuationSettings) -> Shooting:
        """The maps of ``params``, integrated with ``settings``, and their systems."""
        maps = ReturnMaps(params, settings)
        return cls(maps=maps, stick=StickSlipSystem(maps), slip=SlipSystem(maps))

    @property
    def params(self) -> Parameters:
        return self.maps.params

    @property
    def settings(self) -> ContinuationSettings:
        return self.maps.settings


def null_vector(J: FloatArray) -> FloatArray:
    """Unit vector spanning the null space of the full-rank ``(n-1) x n`` matrix ``J``: the
    tangent of a branch."""
    if J.shape == (1, 2):
        t = np.array([-J[0, 1], J[0, 0]])
    elif J.shape == (2, 3):
        t = np.cross(J[0], J[1])
    else:  # pragma: no cover - only the two systems above
        t = np.linalg.svd(J)[2][-1]
    return t / np.linalg.norm(t)
