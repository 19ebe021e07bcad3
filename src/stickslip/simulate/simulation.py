"""A simulation sampled at given times: :func:`simulate`, its :class:`SimulationResult`, and the
default step limit.

Step size and stick phases: while the lower disc sticks, the upper disc and the string form a
stiff pair (rates ``b_u / J_u`` ~ 5 1/s and ``k_theta / b_u`` ~ 0.03 1/s nominally). Once the
fast mode has decayed the error control lets the step grow past DOP853's stability limit
(``|h lambda| ~ 6``, h ~ 2 s), and the error estimate then misses errors of up to ~1e-7 in the
state at the break-away, whatever ``rtol`` (``solve_ivp`` behaves the same). So the default
step limit is :func:`stable_max_step`: 3 over the fastest rate of the linearised dynamics
(0.6 s nominally).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..model import FrictionLaw, Parameters
from .driver import integrate
from .layout import (
    ALPHA,
    DISC_NAMES,
    OK,
    OMEGA_L,
    OMEGA_U,
    STATUS_MESSAGES,
    THETA_U,
    Z_START,
    KernelModel,
    KernelOutput,
)
from .state import (
    State,
    VoltageSchedule,
    friction_laws,
    initial_modes,
    state_from_vector,
    state_vector,
)

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """Samples of a simulation at the requested times (SI units, angles in rad).

    ``mode_u``, ``mode_l``: +1 slipping forwards, -1 backwards, 0 sticking, at each sample (the
    mode on the interval ending at the sample). ``switches``: one row per mode switch with
    columns ``t`` [s], ``disc`` ("upper"/"lower"), ``from_mode``, ``to_mode``.
    ``work_motor``, ``work_dissipated``: energy since the start [J].
    """

    t: FloatArray
    alpha: FloatArray
    omega_u: FloatArray
    omega_l: FloatArray
    theta_u: FloatArray
    z: FloatArray
    mode_u: npt.NDArray[np.int8]
    mode_l: npt.NDArray[np.int8]
    u: FloatArray
    work_motor: FloatArray
    work_dissipated: FloatArray
    switches: pd.DataFrame
    final_state: State
    t_final: float
    n_steps: int
    n_rejected: int
    n_rhs: int
    success: bool
    message: str
    params: Parameters = field(repr=False)

    @property
    def theta_l(self) -> FloatArray:
        return self.theta_u + self.alpha

    @property
    def stored_energy(self) -> FloatArray:
        """Kinetic energy of both discs plus the string's potential energy [J]."""
        p = self.params
        return 0.5 * (p.J_u * self.omega_u**2 + p.J_A * self.omega_l**2 + p.k_theta * self.alpha**2)

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame({
            "t": self.t, "u": self.u, "alpha": self.alpha, "omega_u": self.omega_u,
            "omega_l": self.omega_l, "theta_u": self.theta_u, "theta_l": self.theta_l,
            "mode_u": self.mode_u, "mode_l": self.mode_l,
        })


def stable_max_step(params: Parameters, upper: FrictionLaw | None = None,
                    lower: FrictionLaw | None = None) -> float:
    """A step limit [s] that keeps DOP853 inside its stability region: ``3 / rate``, with
    ``rate`` [1/s] the fastest of the linearised dynamics in any mode: the viscous rates of
    both discs (with the steepest slope of each friction law over 0-30 rad/s) and the string's
    frequencies on either disc."""
    laws = friction_laws(params, upper, lower)
    grid = np.geomspace(1e-3, 30.0, 60)
    slope_u, slope_l = (float(np.max(np.abs(law.dT_c(grid)))) for law in laws)
    return max_step_from_rates(params.J_u, params.J_A, params.k_theta,
                               slope_u + abs(params.db_u) + params.c_theta,
                               slope_l + params.c_theta)


def max_step_from_rates(J_u: float, J_A: float, k_theta: float, damping_u: float,
                        damping_l: float) -> float:
    """``3 / rate`` of :func:`stable_max_step` from the inertias [kg m^2/rad], the stiffness
    [N m/rad] and the largest damping slopes [N m s/rad] of the upper and lower disc."""
    rates = (damping_u / J_u, damping_l / J_A, math.sqrt(k_theta / J_A),
             math.sqrt(k_theta / J_u))
    return 3.0 / max(rates)


def simulate(
    params: Parameters,
    u: VoltageSchedule | float,
    t_eval: npt.ArrayLike,
    *,
    initial: State | None = None,
    t0: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float | None = None,
    max_steps: int = 50_000_000,
    upper: FrictionLaw | None = None,
    lower: FrictionLaw | None = None,
    method: Literal["dop853", "solve_ivp"] = "dop853",
) -> SimulationResult:
    """Simulate model (1)-(4) exactly (event-driven, set-valued friction).

    Parameters
    ----------
    params : Parameters
        Parameter set (Table 1: :data:`stickslip.model.NOMINAL`).
    u : VoltageSchedule or float
        Input voltage [V]; a float is a constant ``u_c``.
    t_eval : array_like
        Sorted sample times [s]; the run goes from ``t0`` (default ``t_eval[0]``) to
        ``t_eval[-1]``.
    initial : State, optional
        Initial state at ``t0``; default: at rest, string relaxed.
    rtol, atol : float
        Tolerances of the DOP853 error control (per step, on alpha, omega_u, omega_l, theta_u
        and the friction states).
    max_step : float, optional
        Largest step [s]; default :func:`stable_max_step` (see the module docstring).
    upper, lower : friction laws, optional
        Replace the parameter set's laws (eqs. 3, 4) by others with the same interface.
    method : {"dop853", "solve_ivp"}
        ``"dop853"``: the compiled kernel. ``"solve_ivp"``: the same event logic on
        :func:`scipy.integrate.solve_ivp` (DOP853) in pure Python, for cross-checks and the
        speed benchmark; it needs no kernel branch, so it runs any law object.

    Returns
    -------
    SimulationResult
    """
    t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
    if t_eval.ndim != 1 or t_eval.size == 0:
        raise ValueError("t_eval must be a non-empty 1-D array of sample times")
    if np.any(np.diff(t_eval) < 0):
        raise ValueError("t_eval must be sorted")
    schedule = VoltageSchedule.of(u)
    t0 = float(t_eval[0]) if t0 is None else float(t0)
    t_end = float(t_eval[-1])
    if t_end < t0:
        raise ValueError(f"t_eval ends at {t_end} before the start t0 = {t0}")
    state = initial or State()
    laws = friction_laws(params, upper, lower)
    if max_step is None:
        max_step = stable_max_step(params, *laws)
    modes0 = initial_modes(params, laws, state, float(schedule(t0)))
    if method == "solve_ivp":
        from .reference import integrate_solve_ivp

        raw = integrate_solve_ivp(params, laws, schedule, state, modes0, t0, t_end, t_eval, rtol,
                                  atol, max_step)
    elif method == "dop853":
        raw = integrate(KernelModel.from_parameters(params, *laws), state_vector(state, laws),
                        modes0, schedule.times, schedule.values, t_eval, t0=t0, t_end=t_end,
                        rtol=rtol, atol=atol, max_step=max_step, max_steps=max_steps)
    else:
        raise ValueError(f"unknown method {method!r}; use 'dop853' or 'solve_ivp'")
    return _result(params, laws, schedule, t_eval, raw)


def _result(params: Parameters, laws, schedule: VoltageSchedule, t_eval: FloatArray,
            raw: KernelOutput) -> SimulationResult:
    y_out = raw.y
    nz = laws[0].n_states + laws[1].n_states
    switches = pd.DataFrame({
        "t": np.asarray(raw.switch_t, dtype=float),
        "disc": pd.Categorical.from_codes(np.asarray(raw.switch_disc, dtype=np.int64),
                                          categories=list(DISC_NAMES)),
        "from_mode": np.asarray(raw.switch_from, dtype=np.int64),
        "to_mode": np.asarray(raw.switch_to, dtype=np.int64),
    })
    return SimulationResult(
        t=t_eval, alpha=y_out[:, ALPHA], omega_u=y_out[:, OMEGA_U], omega_l=y_out[:, OMEGA_L],
        theta_u=y_out[:, THETA_U], z=y_out[:, Z_START : Z_START + nz], mode_u=raw.modes[:, 0],
        mode_l=raw.modes[:, 1], u=schedule(t_eval), work_motor=y_out[:, -2],
        work_dissipated=y_out[:, -1], switches=switches,
        final_state=state_from_vector(raw.y_final, raw.modes_final, laws),
        t_final=float(raw.t), n_steps=int(raw.n_steps), n_rejected=int(raw.n_rejected),
        n_rhs=int(raw.n_rhs), success=raw.status == OK,
        message=STATUS_MESSAGES[int(raw.status)], params=params,
    )


def warm_up() -> float:
    """Compile (or load from the on-disk cache) the kernel; returns the seconds it took."""
    from ..model import NOMINAL

    start = time.perf_counter()
    simulate(NOMINAL, 1.0, np.linspace(0.0, 1.0, 3))
    return time.perf_counter() - start
