"""The inputs of a simulation: the voltage schedule, the state, the initial modes.

:class:`VoltageSchedule` is the piecewise-constant input ``u(t)``; :class:`State` a point of the
state space with the discs' modes; :func:`initial_modes` decides the modes at the start
(slip in the direction of motion; at rest, stick if the static friction can hold the disc,
eq. 2); :func:`state_vector` and :func:`state_from_vector` convert between a :class:`State`
and the kernel's state vector (layout in :mod:`.layout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model import FrictionLaw, Parameters
from .layout import (
    ALPHA,
    DISC_NAMES,
    LOWER,
    N_QUADRATURES,
    OMEGA_L,
    OMEGA_U,
    THETA_U,
    UPPER,
    Z_START,
)

FloatArray = npt.NDArray[np.float64]
Laws = tuple[FrictionLaw, FrictionLaw]


@dataclass(frozen=True, slots=True)
class VoltageSchedule:
    """Piecewise-constant input voltage: ``u(t) = values[k]`` for ``times[k] <= t < times[k+1]``.

    ``times`` [s] strictly increasing, ``values`` [V]. Before ``times[0]`` the first value holds.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise ValueError("a voltage schedule needs as many times as values, at least one")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError(f"voltage step times must increase strictly, got {self.times}")
        if not np.all(np.isfinite(self.values)):
            raise ValueError(f"voltages must be finite, got {self.values}")

    @classmethod
    def constant(cls, u_c: float) -> VoltageSchedule:
        return cls((0.0,), (float(u_c),))

    @classmethod
    def steps(cls, times: npt.ArrayLike, values: npt.ArrayLike) -> VoltageSchedule:
        return cls(tuple(float(x) for x in np.ravel(times)),
                   tuple(float(x) for x in np.ravel(values)))

    @classmethod
    def of(cls, u: VoltageSchedule | float) -> VoltageSchedule:
        """``u`` itself, or the constant schedule of a float ``u_c`` [V]."""
        return u if isinstance(u, VoltageSchedule) else cls.constant(float(u))

    def __call__(self, t: npt.ArrayLike) -> FloatArray:
        idx = np.searchsorted(np.asarray(self.times), np.asarray(t, dtype=float), side="right")
        return np.asarray(self.values)[np.clip(idx - 1, 0, len(self.values) - 1)]


@dataclass(frozen=True, slots=True)
class State:
    """A point of the state space: angles [rad], velocities [rad/s], friction states, modes.

    ``mode_u``/``mode_l`` (+1, 0, -1) matter only where a velocity is 0; ``None`` lets the
    simulator decide from the required static torque.
    """

    alpha: float = 0.0
    omega_u: float = 0.0
    omega_l: float = 0.0
    theta_u: float = 0.0
    z_u: tuple[float, ...] = ()
    z_l: tuple[float, ...] = ()
    mode_u: int | None = None
    mode_l: int | None = None

    @property
    def theta_l(self) -> float:
        return self.theta_u + self.alpha


def friction_laws(params: Parameters, upper: FrictionLaw | None,
                  lower: FrictionLaw | None) -> Laws:
    """The laws to run: the given ones, else the parameter set's (eqs. 3, 4)."""
    return (upper or params.upper_friction, lower or params.lower_friction)


def initial_modes(params: Parameters, laws: Laws, state: State, u0: float) -> tuple[int, int]:
    """Slip in the direction of motion; at rest, stick if the static torque can hold the disc.

    A mode given in ``state`` is kept where it is consistent (a disc at rest may be given a slip
    mode while static friction could hold it); a given stick that static friction cannot hold
    is an error.
    """
    omegas = (state.omega_u, state.omega_l)
    given = (state.mode_u, state.mode_l)
    coupling = params.k_theta * state.alpha + params.c_theta * (state.omega_l - state.omega_u)
    required = (params.k_m * u0 + coupling, -coupling)
    modes = []
    for disc in (UPPER, LOWER):
        if omegas[disc] != 0.0:
            modes.append(int(np.sign(omegas[disc])))
            continue
        theta = state.theta_u if disc == UPPER else state.theta_l
        z = (state.z_u if disc == UPPER else state.z_l) or None
        lo, hi = laws[disc].static_limits(theta, z)
        auto = 1 if required[disc] > hi else (-1 if required[disc] < lo else 0)
        if given[disc] is not None and given[disc] != auto and auto != 0:
            raise ValueError(
                f"the {DISC_NAMES[disc]} disc cannot be in mode {given[disc]}: its required "
                f"static torque {required[disc]:.6g} N m lies outside [{lo:.6g}, {hi:.6g}]"
            )
        modes.append(auto if given[disc] is None else int(given[disc]))
    return modes[0], modes[1]


def state_vector(state: State, laws: Laws) -> FloatArray:
    """The kernel's state vector of ``state`` (friction states at rest unless given, the
    quadratures 0)."""
    nz_u, nz_l = laws[UPPER].n_states, laws[LOWER].n_states
    z_u = state.z_u or (0.0,) * nz_u
    z_l = state.z_l or (0.0,) * nz_l
    if len(z_u) != nz_u or len(z_l) != nz_l:
        raise ValueError(f"initial friction states need {nz_u} (upper) and {nz_l} (lower) values")
    return np.concatenate([[state.alpha, state.omega_u, state.omega_l, state.theta_u],
                           z_u, z_l, [0.0] * N_QUADRATURES]).astype(np.float64)


def state_from_vector(y: Sequence[float], modes: Sequence[int], laws: Laws) -> State:
    """The :class:`State` of a kernel state vector ``y`` in ``modes``."""
    nz_u, nz_l = laws[UPPER].n_states, laws[LOWER].n_states
    return State(
        alpha=float(y[ALPHA]), omega_u=float(y[OMEGA_U]), omega_l=float(y[OMEGA_L]),
        theta_u=float(y[THETA_U]),
        z_u=tuple(float(v) for v in y[Z_START : Z_START + nz_u]),
        z_l=tuple(float(v) for v in y[Z_START + nz_u : Z_START + nz_u + nz_l]),
        mode_u=int(modes[UPPER]), mode_l=int(modes[LOWER]),
    )
