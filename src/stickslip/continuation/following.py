"""The path follower: pseudo-arclength continuation (Keller) of a branch of periodic orbits, the
solutions of one fixed-point system of :mod:`stickslip.continuation.maps`.

A branch is the curve ``P_s(w; u) - w = 0`` in ``(w, u)`` (stick-slip orbits) or
``P(w, m; u) - (w, m) = 0`` in ``(w, m, u)`` (slip orbits); a friction law's acting states
``z`` join the unknowns before ``u`` (:mod:`stickslip.continuation.maps`). :func:`follow`
steps along it from its first orbits; each step is made of four named pieces:

1. **predictor** (:func:`predict`): an Euler step of length ``ds`` along the tangent (the null
   vector of the Jacobian);
2. **corrector** (:func:`correct`): chord Newton on the residual plus the arclength condition,
   with the Jacobian of the last orbit (refreshed once if the iteration stalls); the converged
   orbit gets its own Jacobian, tangent and Floquet multipliers (:func:`converged_point`);
3. **step control** (:func:`step`): steps limited so that ``|du_c| <= u_step``
   (:func:`resolution_step`) and the change of the maximum of ``omega_l`` stays near
   ``omega_step`` (the diagram's resolution), halved where the corrector fails, grown by 1.5
   after a step taken at full length (:func:`next_step_length`);
4. **branch end detection** (:func:`accept`): a slip branch whose ``m`` passes 0 ends at the
   grazing orbit (solved for exactly, :func:`grazing_between`); a stick-slip branch whose stick
   time tends to 0 ends there too (:func:`grazing_ahead`); a slip branch ends when it returns to
   a Hopf point (:func:`at_hopf`) or its largest multiplier exceeds ``max_multiplier``, or
   where it creeps on without moving in the diagram (:func:`creeping`; ``period diverges`` at
   a homoclinic end), any branch when it leaves ``[u_min, u_max]`` or stalls.

Folds in ``u_c`` are passed without special treatment (they are located afterwards,
:func:`stickslip.continuation.branches.turning_points`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..results import ORBIT_SLIP, ORBIT_STICK_SLIP, ORBIT_WORDS
from .maps import (
    FixedPointSystem,
    FloatArray,
    MapReturn,
    Shooting,
    SlipSystem,
    null_vector,
)
from .settings import ContinuationSettings

log = logging.getLogger(__name__)

#: A branch whose accepted steps stay below STALL_FRACTION * ds_max for STALL_STEPS steps in a
#: row has stalled: it is ended (a slip branch close to grazing jumps to the grazing orbit).
STALL_FRACTION, STALL_STEPS = 1e-5, 25
#: So has a slip branch whose last STALL_STEPS orbits moved less than CREEP_FRACTION of the
#: diagram's resolution (``u_step``, ``omega_step``) in u_c and in both extrema of omega_l.
CREEP_FRACTION = 0.1


@dataclass(slots=True)
class BranchPoint:
    """A converged orbit of a branch: unknowns ``y``, its return, Jacobian and tangent."""

    y: FloatArray
    ret: MapReturn
    J: FloatArray
    tangent: FloatArray
    multipliers: tuple[complex, ...]
    grazing: bool = False
    hopf: bool = False  # the end point of a slip branch at a Hopf point (amplitude 0)
    twin: BranchPoint | None = None  # at a grazing orbit: the other family's point


@dataclass(slots=True)
class Segment:
    """A branch of periodic orbits of one kind, in the order it was followed."""

    kind: str
    points: list[BranchPoint]
    start: str  # "hopf", "grazing", "seed ..."
    start_reason: str = ""  # for a branch followed both ways from a seed: why the start ends
    end: str = ""  # why it ended: "grazing", "grazing (known)", "hopf", "range", "failed", ...
    name: str = ""
    hopf_u: float | None = None  # the Hopf point it was started at or ended at


def max_abs_multiplier(point: BranchPoint) -> float:
    """The largest modulus of the orbit's nontrivial Floquet multipliers."""
    return max(abs(m) for m in point.multipliers)


# ---------------------------------------------------------------------------------------------
# Predictor and corrector
# ---------------------------------------------------------------------------------------------
def predict(point: BranchPoint, ds: float) -> FloatArray:
    """The Euler predictor: ``ds`` along the tangent of ``point``."""
    return point.y + ds * point.tangent


def converged_point(system: FixedPointSystem, y: FloatArray, ret: MapReturn, F: FloatArray,
                    t_skip: float, previous: FloatArray | None) -> BranchPoint | None:
    """The orbit ``y`` (residual ``F``) as a point of its branch: its Jacobian, its tangent
    (oriented along ``previous``, if given) and multipliers; None if the Jacobian fails."""
    J = system.jacobian(y, F, t_skip)
    if J is None or not np.all(np.isfinite(J)):
        return None
    t = null_vector(J)
    if previous is not None and float(t @ previous) < 0:
        t = -t
    return BranchPoint(y=y, ret=ret, J=J, tangent=t, multipliers=system.multipliers(J))


def correct(system: FixedPointSystem, y_guess: FloatArray, J: FloatArray, t_skip: float,
            constraint: tuple[FloatArray, FloatArray] | None, fixed: int | None = None
            ) -> tuple[FloatArray, MapReturn, FloatArray] | None:
    """The corrector: chord Newton on ``F(y) = 0`` plus either the arclength condition
    ``t . (y - y_pred) = 0`` (``constraint = (t, y_pred)``) or ``y[fixed] = y_guess[fixed]``.

    ``J`` is refreshed once if the chord iteration stalls (the residual falls by less than
    half). Returns the orbit, its return and residual once ``max |F| < newton_tol``; None if it
    diverges or ``max_newton`` iterations do not reach it.
    """
    s = system.maps.settings
    y = y_guess.copy()
    tol = s.newton_tol
    refreshed = False
    previous_norm = math.inf
    for _ in range(s.max_newton):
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


def correct_at_fixed(system: FixedPointSystem, y: FloatArray, J: FloatArray, t_skip: float,
                     fixed: int, previous: FloatArray | None) -> BranchPoint | None:
    """:func:`correct` with ``y[fixed]`` held, then :func:`converged_point`: the orbit near
    ``y`` with that coordinate (a start of a branch, or a grazing orbit: ``m = 0``)."""
    res = correct(system, y, J, t_skip, None, fixed=fixed)
    if res is None:
        return None
    y, ret, F = res
    return converged_point(system, y, ret, F, t_skip, previous)


def jacobian_at(system: FixedPointSystem, y: FloatArray, t_skip: float) -> FloatArray | None:
    """The Jacobian of ``system`` at ``y``, from a fresh residual; None if either fails."""
    F, _ = system.residual(y, t_skip)
    if F is None:
        return None
    return system.jacobian(y, F, t_skip)


def solve_at_fixed(system: FixedPointSystem, y: FloatArray, t_skip: float, fixed: int,
                   previous: FloatArray | None) -> BranchPoint | None:
    """:func:`correct_at_fixed` from ``y`` with the Jacobian there (a start without a branch
    point nearby, or a map that is singular at the last one)."""
    J = jacobian_at(system, y, t_skip)
    if J is None:
        return None
    return correct_at_fixed(system, y, J, t_skip, fixed, previous)


# ---------------------------------------------------------------------------------------------
# Step control
# ---------------------------------------------------------------------------------------------
def resolution_step(tangent: FloatArray, U: int, settings: ContinuationSettings) -> float:
    """The longest step along ``tangent`` that keeps ``|du_c| <= u_step`` (0.95 u_step: room
    for the corrector)."""
    return 0.95 * settings.u_step / max(abs(tangent[U]), 1e-12)


def _amplitude_shortening(ret: MapReturn, previous: BranchPoint, ds: float,
                          settings: ContinuationSettings) -> float | None:
    """The factor to shorten a step of length ``ds`` by if it changed the maximum of
    ``omega_l`` by more than ``2 omega_step`` (too coarse in amplitude); else None."""
    d_omega = abs(ret.omega_l[1] - previous.ret.omega_l[1])
    if d_omega > 2.0 * settings.omega_step and ds > 20 * settings.ds_min:
        return max(0.1, 0.8 * settings.omega_step / d_omega)
    return None


def _jumped_family(system: FixedPointSystem, ret: MapReturn, previous: BranchPoint) -> bool:
    """Whether a stick-slip step converged on another family (several sticks per period)."""
    return system.kind == ORBIT_STICK_SLIP and ret.period > 3.0 * previous.ret.period + 1.0


def step(system: FixedPointSystem, previous: BranchPoint, ds: float
         ) -> tuple[BranchPoint | None, float]:
    """One continuation step from ``previous``, of length at most ``ds``: predictor and
    corrector, the step shortened (:func:`resolution_step`, the amplitude) and halved until
    the corrector converges or the step is below ``ds_min``.

    Returns the next orbit (None if none converged) and the length of the last step tried.
    """
    s = system.maps.settings
    t = previous.tangent
    ds_try = min(ds, s.ds_max, resolution_step(t, system.U, s))
    t_skip = 0.2 * previous.ret.period
    system.near(previous.ret)
    while ds_try >= s.ds_min:
        y_pred = predict(previous, ds_try)
        res = correct(system, y_pred, previous.J, t_skip, (t, y_pred))
        if res is not None:
            y, ret, F = res
            if not _jumped_family(system, ret, previous):
                shorten = _amplitude_shortening(ret, previous, ds_try, s)
                if shorten is not None:
                    ds_try *= shorten
                    continue
                nxt = converged_point(system, y, ret, F, t_skip, t)
                if nxt is not None:
                    return nxt, ds_try
        ds_try *= 0.5
    return None, ds_try


def next_step_length(taken: float, tried: float, settings: ContinuationSettings) -> float:
    """The next step: grown by 1.5 after a step ``taken`` at the full length ``tried``, else
    kept; at most ``ds_max``."""
    return min(taken * (1.5 if taken == tried else 1.0), settings.ds_max)


# ---------------------------------------------------------------------------------------------
# Branch end detection
# ---------------------------------------------------------------------------------------------
def at_hopf(seg: Segment, settings: ContinuationSettings) -> bool:
    """A slip branch has shrunk back to (nearly) an equilibrium: its peak-to-peak amplitude
    decreases and is below that of the first orbit of a branch born at a Hopf point."""
    if len(seg.points) < 3:
        return False
    p, q = seg.points[-1], seg.points[-2]
    amp = p.ret.omega_l[1] - p.ret.omega_l[0]
    amp_prev = q.ret.omega_l[1] - q.ret.omega_l[0]
    omega = 0.5 * (p.ret.omega_l[0] + p.ret.omega_l[1])
    return amp < amp_prev and amp < 1.5 * 2.0 * settings.hopf_amplitude * omega


def creeping(seg: Segment, U: int, settings: ContinuationSettings) -> bool:
    """Whether the last :data:`STALL_STEPS` orbits of a slip branch moved less than
    :data:`CREEP_FRACTION` of the diagram's resolution: it creeps towards an end it does not
    reach in a bounded number of orbits, such as a homoclinic orbit (the period grows without
    bound while u_c converges; its arclength steps, in the period's unknowns too, stay long)."""
    if seg.kind != ORBIT_SLIP or len(seg.points) <= STALL_STEPS:
        return False
    p, q = seg.points[-1], seg.points[-1 - STALL_STEPS]
    return (abs(p.y[U] - q.y[U]) < CREEP_FRACTION * settings.u_step
            and np.all(np.abs(np.subtract(p.ret.omega_l, q.ret.omega_l))
                       < CREEP_FRACTION * settings.omega_step))


def _grazing(point: BranchPoint | None) -> BranchPoint | None:
    if point is not None:
        point.grazing = True
    return point


def grazing_between(slip: SlipSystem, before: BranchPoint, after: BranchPoint
                    ) -> BranchPoint | None:
    """The grazing orbit (m = 0) between two slip-branch points with m of either sign."""
    m0, m1 = before.y[1], after.y[1]
    y = before.y + (after.y - before.y) * (m0 / (m0 - m1))
    y[1] = 0.0
    t_skip = 0.2 * before.ret.period
    slip.near(before.ret)
    return _grazing(correct_at_fixed(slip, y, after.J, t_skip, 1, before.tangent))


def grazing_near(slip: SlipSystem, near: BranchPoint) -> BranchPoint | None:
    """The grazing orbit (m = 0) by Newton in (w, u) from the slip orbit ``near``, with a
    fresh Jacobian at m = 0 (for maps that are singular in m there)."""
    y = near.y.copy()
    y[1] = 0.0
    t_skip = 0.2 * near.ret.period
    slip.near(near.ret)
    return _grazing(solve_at_fixed(slip, y, t_skip, 1, near.tangent))


def grazing_ahead(shooting: Shooting, seg: Segment, reach: float) -> BranchPoint | None:
    """When the stick time of a stick-slip branch heads to 0 within the next step (of length
    ``reach``), the grazing orbit there (a slip orbit with m = 0), or None; also None when the
    stick-slip branch goes on past the grazing voltage (:func:`_goes_on_beyond`)."""
    slip = shooting.slip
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
    y = slip_point(p.y)
    t_skip = 0.2 * p.ret.period
    slip.near(p.ret)
    J = jacobian_at(slip, y, t_skip)
    if J is None:
        return None
    res = correct(slip, y, J, t_skip, None, fixed=1)
    if res is None:
        return None
    yg, ret, Fg = res
    # Ahead of the last point, and not far.
    ahead = stick_slip_point(yg) - p.y
    if float(ahead @ p.tangent) <= 0 or np.linalg.norm(ahead) > 3 * max(remaining, 1e-3):
        return None
    g = converged_point(slip, yg, ret, Fg, t_skip, None)
    if g is None or _goes_on_beyond(shooting.stick, g, p, t_skip):
        return None
    return _grazing(g)


def _goes_on_beyond(stick: FixedPointSystem, g: BranchPoint, last: BranchPoint,
                    t_skip: float) -> bool:
    """Whether a stick-slip orbit beside ``last`` still exists a little beyond the grazing
    voltage of ``g`` (half the remaining distance in u_c further): then the branch passes the
    grazing voltage and turns in a fold before it grazes (a dwell-time stiction can do this:
    its stick time collapses near the fold), and ``g`` is not its end."""
    y = last.y.copy()
    y[-1] = g.y[-1] + 0.5 * (g.y[-1] - last.y[-1])
    stick.near(last.ret)
    beyond = solve_at_fixed(stick, y, t_skip, stick.U, None)
    return beyond is not None and beyond.ret.stick_time > 0.5 * last.ret.stick_time


def slip_point(y: FloatArray) -> FloatArray:
    """A stick-slip system's unknowns ``(w, z, u)`` as the slip system's at ``m = 0`` (the
    grazing orbit both families share)."""
    return np.insert(y, 1, 0.0)


def stick_slip_point(y: FloatArray) -> FloatArray:
    """A slip system's unknowns ``(w, m, z, u)`` without ``m``: the stick-slip system's."""
    return np.delete(y, 1)


def as_stick_slip_end(last: BranchPoint, grazing: BranchPoint) -> BranchPoint:
    """The grazing orbit (a slip-system point) as the end point of the stick-slip branch whose
    last orbit is ``last`` (its Jacobian, tangent and multipliers: the stick-slip side's)."""
    return BranchPoint(y=stick_slip_point(grazing.y), ret=grazing.ret, J=last.J,
                       tangent=last.tangent, multipliers=last.multipliers, grazing=True,
                       twin=grazing)


def hopf_end(u_h: float, omega_h: float, z_h: tuple[float, ...], like: BranchPoint
             ) -> BranchPoint:
    """The Hopf point itself (friction states ``z_h``, the equilibrium's) as the
    zero-amplitude end of a slip branch."""
    y = np.array([omega_h, omega_h, *z_h, u_h])
    ret = MapReturn(w=omega_h, m=omega_h, period=like.ret.period, stuck=False, ok=True,
                    stick_time=0.0, omega_l=(omega_h, omega_h), omega_u=(omega_h, omega_h),
                    z=tuple(z_h))
    return BranchPoint(y=y, ret=ret, J=like.J, tangent=like.tangent,
                       multipliers=like.multipliers, hopf=True)


def accept(shooting: Shooting, system: FixedPointSystem, seg: Segment, previous: BranchPoint,
           nxt: BranchPoint, stalled: bool) -> str:
    """Append the converged orbit ``nxt`` to ``seg`` -- or the grazing orbit on the way to it
    -- and say why the branch ends there (``""``: it goes on). ``stalled``: the steps have been
    tiny for :data:`STALL_STEPS` steps in a row; a slip branch also stalls where it creeps
    (:func:`creeping`), and ends as ``period diverges`` where its period grows meanwhile."""
    s = shooting.settings
    U = system.U
    slip = system.kind == ORBIT_SLIP
    word = ORBIT_WORDS[system.kind]
    if slip and nxt.y[1] < 0.0 <= previous.y[1]:  # m changes sign: grazing in between
        g = grazing_between(shooting.slip, previous, nxt)
        if g is not None:
            seg.points.append(g)
            return "grazing"
    seg.points.append(nxt)
    u = nxt.y[U]
    if len(seg.points) % 100 == 0:
        log.info("  %s branch: %d orbits, at u_c = %.6f V", word, len(seg.points), u)
    if not s.u_min <= u <= s.u_max:
        return "range"
    if slip and max_abs_multiplier(nxt) > s.max_multiplier:
        log.info("  slip branch ends at u_c = %.6f V: multiplier %.3g", u,
                 max_abs_multiplier(nxt))
        return "multiplier above max_multiplier"
    if slip and at_hopf(seg, s):
        return "hopf"
    if not slip:
        g = grazing_ahead(shooting, seg, min(s.ds_max, resolution_step(nxt.tangent, U, s)))
        if g is not None:
            seg.points.append(as_stick_slip_end(seg.points[-1], g))
            return "grazing"
    if stalled or creeping(seg, U, s):
        # A branch that creeps on with tiny steps (a nearly singular map: a friction law with
        # infinite slope at omega = 0 near grazing, or a very sharp Stribeck drop).
        amplitude = nxt.ret.omega_l[1] - nxt.ret.omega_l[0]
        if slip and 0.0 < nxt.y[1] < 0.05 * amplitude:
            g = grazing_near(shooting.slip, nxt)
            if g is not None and (g.y - nxt.y) @ nxt.tangent > 0:
                seg.points.append(g)
                return "grazing"
        if slip and nxt.ret.period > seg.points[-1 - STALL_STEPS].ret.period:
            log.info("  slip branch creeps at u_c = %.6f V, its period growing (%.4g s): a "
                     "homoclinic end", nxt.y[U], nxt.ret.period)
            return "period diverges"
        log.info("  %s branch stalls at u_c = %.6f V", word, nxt.y[U])
        return "stalled"
    return ""


def _failure(seg: Segment) -> str:
    """Why no step converged: the period diverges (an end of a stick-slip branch) or not."""
    periods = [q.ret.period for q in seg.points]
    diverging = len(periods) > 3 and periods[-1] > 4 * float(np.median(periods))
    return "period diverges" if diverging else "failed"


# ---------------------------------------------------------------------------------------------
# The follower
# ---------------------------------------------------------------------------------------------
def follow(shooting: Shooting, system: FixedPointSystem, first: list[BranchPoint], start: str,
           ds0: float) -> Segment:
    """Pseudo-arclength continuation of ``system``'s branch from the points ``first`` along the
    last one's tangent, first step ``ds0``, until it ends (module docstring; ``Segment.end``
    says why)."""
    seg = Segment(kind=system.kind, points=list(first), start=start)
    s = shooting.settings
    word = ORBIT_WORDS[system.kind]
    ds = ds0
    stalled = 0
    while True:
        p = seg.points[-1]
        if len(seg.points) >= s.max_points:
            seg.end = "max_points"
            break
        nxt, ds_try = step(system, p, ds)
        if nxt is None:
            seg.end = _failure(seg)
            log.info("  %s branch ends (%s) at u_c = %.6f V", word, seg.end, p.y[system.U])
            break
        stalled = stalled + 1 if ds_try < STALL_FRACTION * s.ds_max else 0
        seg.end = accept(shooting, system, seg, p, nxt, stalled >= STALL_STEPS)
        if seg.end:
            break
        ds = next_step_length(ds_try, ds, s)
    log.info("  %s branch: %d orbits, end: %s", word, len(seg.points), seg.end)
    return seg
