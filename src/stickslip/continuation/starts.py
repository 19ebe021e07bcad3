"""The first orbits of the branches of periodic orbits: at a Hopf point, at a stick-slip cycle
simulated from rest (a seed), and on the other family's side of a grazing orbit.

- A branch born at a Hopf point starts with a small slip orbit from the critical eigenvector
  of the linearisation, amplitude ``hopf_amplitude * omega_h`` (:func:`from_hopf`).
- A seed is the stick-slip cycle a simulation from rest reaches at one voltage
  (:func:`from_seed`): it catches branches not connected to a Hopf point.
- At a grazing orbit the slip and the stick-slip families meet: the family the branch did not
  arrive on is started there, into its own side (:func:`stick_slip_from_grazing`,
  :func:`slip_from_grazing`).
"""

from __future__ import annotations

import math

import numpy as np

from ..simulate import flow, simulate
from ..thresholds import jacobian
from .following import BranchPoint, converged_point, correct, solve_at_fixed, stick_slip_point
from .maps import Shooting, null_vector


def from_hopf(shooting: Shooting, u_h: float, omega_h: float) -> BranchPoint | None:
    """The first slip orbit of the branch born at the Hopf point ``(u_h, omega_h)``, its
    tangent towards growing amplitude; None if none converges."""
    slip = shooting.slip
    J = jacobian(shooting.params, omega_h)
    ev, vecs = np.linalg.eig(J)
    i = int(np.argmax(ev.imag))
    lam, v = ev[i], vecs[:, i]
    freq = float(lam.imag)
    v_l = v[1] + v[2]  # omega_l = omega_u + alpha_dot
    amp = shooting.settings.hopf_amplitude * omega_h
    eps = amp / abs(v_l)
    phase = -np.conj(v_l) / abs(v_l)  # where Re(v_l e^{i phi}) = -|v_l|: omega_l minimal
    w0 = omega_h + eps * float((v[1] * phase).real)
    m0 = omega_h - amp
    # The friction states (components 3... of the eigenvector) on the same small orbit.
    z0 = np.add(shooting.maps.steady(omega_h), eps * (v[3:] * phase).real)
    y = np.array([w0, m0, *z0, u_h])
    period = 2 * math.pi / freq
    t_skip = 0.25 * period
    slip.gate = omega_h  # the minimum of a small orbit lies below omega_eq
    pt = solve_at_fixed(slip, y, t_skip, 1, None)
    if pt is None:
        return None
    if pt.tangent[1] > 0:  # grow: the minimum of omega_l decreases
        pt.tangent = -pt.tangent
    return pt


def from_seed(shooting: Shooting, u: float) -> BranchPoint | None:
    """The stick-slip cycle reached from rest at ``u`` (None if it is not one)."""
    s, params, stick = shooting.settings, shooting.params, shooting.stick
    res = simulate(params, u, np.array([0.0, 400.0]), rtol=1e-9)
    sw = res.switches
    ba = sw[(sw.disc == "lower") & (sw.from_mode == 0) & (sw.to_mode == 1)].t.to_numpy()
    if ba.size < 4 or ba[-1] < 300.0:
        return None
    r = flow(params, u, res.final_state, t0=res.t_final, t_end=res.t_final + 600.0,
             stop_switch=("lower", 0, 1), rtol=s.rtol, atol=s.atol)
    if r.stopped_by != "switch":
        return None
    period = float(np.diff(ba[-3:]).mean())
    y = np.array([r.state.omega_u, *shooting.maps.acting(r.state), u])
    t_skip = 0.2 * period
    stick.gate = math.inf
    return solve_at_fixed(stick, y, t_skip, stick.U, None)  # at the seed voltage


def stick_slip_from_grazing(shooting: Shooting, g: BranchPoint) -> list[BranchPoint] | None:
    """First points of the stick-slip branch leaving the grazing orbit ``g`` (a slip-branch
    point): ``g`` itself as a stick-slip point, then the first converged stick-slip orbit;
    None if none converges."""
    stick = shooting.stick
    y_g = stick_slip_point(g.y)
    # The stick side is where the virtual return dips below 0: -grad of P_m in (w, z, u).
    n = -stick_slip_point(g.J[1])
    n /= np.linalg.norm(n)
    t_skip = 0.2 * g.ret.period
    stick.near(g.ret)
    for delta in (1e-4, 1e-3, 1e-5):
        y_in = y_g + delta * n
        F, _ = stick.residual(y_in, t_skip)
        if F is None:
            continue
        J = stick.jacobian(y_in, F, t_skip)
        if J is None:
            continue
        t = null_vector(J)
        if t @ n < 0:
            t = -t
        # Step along the branch into the stick side and correct.
        ds = max(10 * delta, 1e-3)
        y_pred = y_g + ds * t
        res = correct(stick, y_pred, J, t_skip, (t, y_pred))
        if res is None:
            continue
        y, ret, F = res
        pt = converged_point(stick, y, ret, F, t_skip, t)
        if pt is None:
            continue
        # The grazing orbit as a stick-slip point: its multiplier is the stick-slip side's
        # limit, taken from the next point.
        first = BranchPoint(y=y_g, ret=g.ret, J=pt.J,
                            tangent=pt.tangent, multipliers=pt.multipliers, grazing=True,
                            twin=g)
        return [first, pt]
    return None


def slip_from_grazing(g: BranchPoint) -> list[BranchPoint]:
    """The grazing orbit (the ``twin`` of the stick-slip branch's end point) as the first
    point of the slip branch leaving it, into m > 0."""
    twin = g.twin if g.twin is not None else g
    t = twin.tangent.copy()
    if t[1] < 0:
        t = -t
    return [BranchPoint(y=twin.y.copy(), ret=twin.ret, J=twin.J, tangent=t,
                        multipliers=twin.multipliers, grazing=True, twin=g)]
