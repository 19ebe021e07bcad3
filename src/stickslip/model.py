"""The drill-string model of Mihajlovic et al. (2006), eqs. (1)-(4) and Table 1.

Equations of motion (eq. 1), with ``alpha = theta_l - theta_u``::

    J_u  d(omega_u)/dt = k_m u + k_theta alpha + c_theta (omega_l - omega_u) - T_fu(omega_u)
    J_A  d(omega_l)/dt =       - k_theta alpha - c_theta (omega_l - omega_u) - T_fl(omega_l)

``c_theta`` (string damping) is not in the paper; it is 0 in the nominal set and exists so that the
virtual set-up and later model extensions can use it.

The friction torques are set-valued (eq. 2): for ``omega != 0`` they equal
``T_c(omega) sgn(omega)``; at ``omega = 0`` they may take any value in the static interval
``[-T_c(0-), T_c(0+)]``. Each law is a small frozen object with the same interface, so the
simulator never needs to know which law it runs:

- ``T_c(omega)``: the velocity dependency (eqs. 3, 4), the friction magnitude for ``omega != 0``;
- ``slip_torque(omega, direction, theta, z)``: the torque while slipping in ``direction``
  (+1 or -1), continued smoothly through 0 so that an integrator may step slightly past a zero
  crossing; ``theta`` is the disc's angle and ``z`` the law's internal states (both unused by
  the paper's laws);
- ``static_limits(theta, z)``: ``(-T_c(0-), T_c(0+))``, which must equal the slip torque at
  ``omega = 0`` in either direction;
- ``n_states``: number of internal friction states (0 for the paper's static laws; a law with
  memory, dwell-time stiction or a thermal state declares its own and the state vector grows);
- ``kernel_kind`` and ``kernel_params()``: the law's identity and parameters for the compiled
  simulator (:mod:`stickslip.simulate`). The parameters go in the order of the dataclass's
  fields, and :func:`kernel_slots` names each slot by its field, so that the kernel reads
  ``fp[disc, ES_THERMAL_BETA]`` rather than a position (:mod:`stickslip.simulate.friction`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Protocol

import numpy as np
import numpy.typing as npt
import yaml

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]

# Kernel identities of the friction laws (dispatched on in stickslip.simulate).
KIND_ASYMMETRIC_COULOMB_VISCOUS = 0
KIND_STRIBECK_VISCOUS = 1
KIND_EXTENDED_STRIBECK = 2


class FrictionLaw(Protocol):
    """Interface shared by all friction laws (see module docstring)."""

    n_states: int
    kernel_kind: ClassVar[int]

    def T_c(self, omega: ArrayLike) -> FloatArray: ...
    def dT_c(self, omega: ArrayLike) -> FloatArray: ...
    def slip_torque(self, omega: ArrayLike, direction: int, theta: float = 0.0,
                    z: ArrayLike | None = None) -> FloatArray: ...
    def static_limits(self, theta: float = 0.0, z: ArrayLike | None = None) -> tuple[float, float]:
        ...
    def kernel_params(self) -> FloatArray: ...


def _sign(x: ArrayLike) -> FloatArray:
    return np.sign(np.asarray(x, dtype=float))


def kernel_slots(law: type) -> dict[str, int]:
    """Slot of each parameter of a friction law in its ``kernel_params()``, by name.

    The slots are the order of the law's dataclass fields (its declaration), so a field added
    anywhere moves the packing and the kernel's named slots together.
    """
    return {f.name: i for i, f in enumerate(dataclasses.fields(law))}


def _kernel_params(law: FrictionLaw) -> FloatArray:
    """The law's parameters in the order of :func:`kernel_slots`."""
    return np.array([getattr(law, f.name) for f in dataclasses.fields(law)], dtype=float)


@dataclass(frozen=True, slots=True)
class AsymmetricCoulombViscous:
    """Upper-disc friction, eq. (3): ``T_cu(w) = T_su + dT_su sgn(w) + b_u |w| + db_u w``.

    ``T_su``, ``dT_su`` [N m]; ``b_u``, ``db_u`` [N m s/rad].
    Static interval ``[-T_cu(0-), T_cu(0+)] = [-(T_su - dT_su), T_su + dT_su]``.
    """

    T_su: float
    dT_su: float
    b_u: float
    db_u: float
    n_states: ClassVar[int] = 0
    kernel_kind: ClassVar[int] = KIND_ASYMMETRIC_COULOMB_VISCOUS

    def T_c(self, omega: ArrayLike) -> FloatArray:
        w = np.asarray(omega, dtype=float)
        return self.T_su + self.dT_su * _sign(w) + self.b_u * np.abs(w) + self.db_u * w

    def dT_c(self, omega: ArrayLike) -> FloatArray:
        """``d T_cu / d omega`` for ``omega > 0`` (the branch the thresholds use)."""
        w = np.asarray(omega, dtype=float)
        return np.full_like(w, self.b_u + self.db_u)

    def slip_torque(self, omega: ArrayLike, direction: int, theta: float = 0.0,
                    z: ArrayLike | None = None) -> FloatArray:
        s = float(direction)
        w = np.asarray(omega, dtype=float)
        return s * (self.T_su + self.dT_su * s) + (self.b_u + self.db_u * s) * w

    def static_limits(self, theta: float = 0.0, z: ArrayLike | None = None) -> tuple[float, float]:
        return (-(self.T_su - self.dT_su), self.T_su + self.dT_su)

    def kernel_params(self) -> FloatArray:
        return _kernel_params(self)


def stribeck_decay(omega: ArrayLike, omega_sl: ArrayLike, delta_sl: ArrayLike) -> FloatArray:
    """The Stribeck part of eq. (4), ``exp(-|omega/omega_sl|^delta_sl)`` [-]: 1 at rest, 0 in
    full-film lubrication. The one implementation outside the compiled kernel (whose copy,
    :mod:`stickslip.simulate.friction`, is tested equal to the laws here)."""
    return np.exp(-(np.abs(np.asarray(omega, dtype=float) / omega_sl) ** delta_sl))


@dataclass(frozen=True, slots=True)
class StribeckViscous:
    """Lower-disc friction, eq. (4): ``T_cl(w) = T_cl + (T_sl - T_cl) exp(-|w/omega_sl|^delta_sl)
    + b_l |w|``.

    ``T_sl`` (static level), ``T_cl`` (Coulomb level) [N m]; ``omega_sl`` (Stribeck velocity)
    [rad/s]; ``delta_sl`` (Stribeck shape) [-]; ``b_l`` (viscous) [N m s/rad].
    Symmetric: static interval ``[-T_sl, T_sl]``.
    """

    T_sl: float
    T_cl: float
    omega_sl: float
    delta_sl: float
    b_l: float
    n_states: ClassVar[int] = 0
    kernel_kind: ClassVar[int] = KIND_STRIBECK_VISCOUS

    def T_c(self, omega: ArrayLike) -> FloatArray:
        w = np.abs(np.asarray(omega, dtype=float))
        stribeck = (self.T_sl - self.T_cl) * stribeck_decay(w, self.omega_sl, self.delta_sl)
        return self.T_cl + stribeck + self.b_l * w

    def dT_c(self, omega: ArrayLike) -> FloatArray:
        """``d T_cl / d omega`` for ``omega > 0``."""
        x = np.asarray(omega, dtype=float) / self.omega_sl
        decay = np.exp(-(x**self.delta_sl))
        slope = -(self.T_sl - self.T_cl) * self.delta_sl / self.omega_sl * x ** (self.delta_sl - 1)
        return slope * decay + self.b_l

    def slip_torque(self, omega: ArrayLike, direction: int, theta: float = 0.0,
                    z: ArrayLike | None = None) -> FloatArray:
        s = float(direction)
        w = np.asarray(omega, dtype=float)
        stribeck = (self.T_sl - self.T_cl) * stribeck_decay(w, self.omega_sl, self.delta_sl)
        return s * (self.T_cl + stribeck) + self.b_l * w

    def static_limits(self, theta: float = 0.0, z: ArrayLike | None = None) -> tuple[float, float]:
        return (-self.T_sl, self.T_sl)

    def kernel_params(self) -> FloatArray:
        return _kernel_params(self)


@dataclass(frozen=True, slots=True)
class ExtendedStribeck:
    """Eq. (4) plus physical effects the paper's model lacks (used by the virtual set-up).

    Every effect is off at its default strength, where the law equals :class:`StribeckViscous`.
    Internal states ``z = [v_f, z_d, dTheta, m_s]``::

        ripple (position_friction):   g = 1 + ripple cos(ripple_order theta_l + ripple_phase)
        memory (frictional_memory):   memory_tau dv_f/dt = omega - v_f;  the Stribeck part sees
                                      v = v_f (a friction lag), or v = omega if memory_tau = 0
        memory, LuGre-type (its       the Stribeck factor S = exp(-|v/omega_sl'|^delta_sl) is
        "slip" form):                 the state 1 + m_s, which relaxes to its steady value over
                                      a slip angle: dm_s/dt = (T_sl / memory_slip) |omega| / G
                                      (S(omega) - 1 - m_s) while slipping, G the steady level
                                      T_cl + (T_sl + z_d - T_cl) S(omega); m_s = 0 at every
                                      break-away (the bristles are saturated at the static
                                      level) and frozen while stuck. This is LuGre's bristle
                                      state (dz/dt = omega - sigma_0 |omega| z / G, friction
                                      sigma_0 z) with sigma_0 = T_sl / memory_slip, micro-damping
                                      sigma_1 = 0 and the presliding left set-valued (eq. 2);
                                      with memory_slip > 0 the lag v_f is not used
        dwell (dwell_stiction):       dz_d/dt = (dwell_gain - z_d)/dwell_tau while sticking,
                                      -z_d/dwell_reset_tau while slipping; static level T_sl + z_d
        thermal (thermal_drift):      C dTheta/dt = T_f omega - h dTheta (friction power heats the
                                      oil); viscosity mu ~ exp(-beta dTheta) scales b_l by
                                      exp(-beta dTheta) and omega_sl by exp(+beta dTheta)
                                      (thinner oil: full-film lubrication at higher speed)
        drag (quadratic_drag):        + b_q omega |omega|, a friction curve outside eq. (4)'s
                                      form (the oil's hydrodynamic drag)

    Slip torque (direction ``s``)::

        T = g [ s (T_cl + (T_sl + z_d - T_cl) exp(-|v/omega_sl'|^delta_sl)) ] + b_l' omega
            + b_q omega |omega|

    and the static interval is ``g (T_cl + (T_sl + z_d - T_cl) exp(-|v_f/omega_sl'|^delta_sl))``
    on either side, which equals the slip torque at ``omega = 0``. Units: torques [N m],
    ``omega_sl`` [rad/s], ``b_l`` [N m s/rad], ``ripple`` [-], ``ripple_phase`` [rad],
    ``ripple_order`` [1/rev], times [s], ``memory_slip`` [rad], ``thermal_beta`` [1/K],
    ``thermal_C`` [J/K], ``thermal_h`` [W/K], ``b_q`` [N m s^2/rad^2].
    """

    T_sl: float
    T_cl: float
    omega_sl: float
    delta_sl: float
    b_l: float
    ripple: float = 0.0
    ripple_phase: float = 0.0
    ripple_order: float = 1.0
    memory_tau: float = 0.0
    memory_slip: float = 0.0
    dwell_gain: float = 0.0
    dwell_tau: float = 1.0
    dwell_reset_tau: float = 0.02
    thermal_beta: float = 0.0
    thermal_C: float = 1.0
    thermal_h: float = 0.0
    b_q: float = 0.0
    n_states: ClassVar[int] = 4
    state_names: ClassVar[tuple[str, ...]] = ("v_f", "z_d", "dTheta", "m_s")
    kernel_kind: ClassVar[int] = KIND_EXTENDED_STRIBECK

    def __post_init__(self) -> None:
        if not 0.0 <= self.ripple < 1.0:
            raise ValueError(f"ripple must be in [0, 1), got {self.ripple}")
        for key in ("memory_tau", "memory_slip", "dwell_gain", "thermal_beta", "thermal_h",
                    "b_q"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"{key} must be >= 0, got {getattr(self, key)}")
        for key in ("dwell_tau", "dwell_reset_tau", "thermal_C", "omega_sl", "delta_sl"):
            if getattr(self, key) <= 0.0:
                raise ValueError(f"{key} must be > 0, got {getattr(self, key)}")

    @classmethod
    def from_law(cls, law: StribeckViscous, **effects: float) -> ExtendedStribeck:
        return cls(law.T_sl, law.T_cl, law.omega_sl, law.delta_sl, law.b_l, **effects)

    def _parts(self, theta: float, z: ArrayLike | None):
        v_f, z_d, d_theta, m_s = (0.0,) * 4 if z is None else (float(x) for x in z)
        g = 1.0 + self.ripple * np.cos(self.ripple_order * theta + self.ripple_phase)
        visc = np.exp(-self.thermal_beta * d_theta)
        return v_f, z_d, m_s, g, self.b_l * visc, self.omega_sl / visc

    def T_c(self, omega: ArrayLike) -> FloatArray:
        """The velocity dependency with all states at rest (no ripple phase, no memory)."""
        w = np.asarray(omega, dtype=float)
        return (StribeckViscous(self.T_sl, self.T_cl, self.omega_sl, self.delta_sl,
                                self.b_l).T_c(w) + self.b_q * w**2)

    def dT_c(self, omega: ArrayLike) -> FloatArray:
        w = np.asarray(omega, dtype=float)
        return (StribeckViscous(self.T_sl, self.T_cl, self.omega_sl, self.delta_sl,
                                self.b_l).dT_c(w) + 2.0 * self.b_q * np.abs(w))

    def slip_torque(self, omega: ArrayLike, direction: int, theta: float = 0.0,
                    z: ArrayLike | None = None) -> FloatArray:
        v_f, z_d, m_s, g, b, w_s = self._parts(theta, z)
        w = np.asarray(omega, dtype=float)
        v = v_f if self.memory_tau > 0.0 else w
        decay = 1.0 + m_s if self.memory_slip > 0.0 else stribeck_decay(v, w_s, self.delta_sl)
        return (g * direction * (self.T_cl + (self.T_sl + z_d - self.T_cl) * decay) + b * w
                + self.b_q * w * np.abs(w))

    def static_limits(self, theta: float = 0.0, z: ArrayLike | None = None) -> tuple[float, float]:
        v_f, z_d, _, g, _, w_s = self._parts(theta, z)
        # (a LuGre-type state breaks away at the static level: m_s = 0 then)
        lagged = self.memory_tau > 0.0 and not self.memory_slip > 0.0
        decay = stribeck_decay(v_f, w_s, self.delta_sl) if lagged else 1.0
        level = g * (self.T_cl + (self.T_sl + z_d - self.T_cl) * decay)
        return (-float(level), float(level))

    def kernel_params(self) -> FloatArray:
        return _kernel_params(self)

    # -- the internal states on a periodic orbit (continuation) -------------------------------
    def state_rates(self, omega: float, mode: int, z: ArrayLike, theta: float = 0.0
                    ) -> FloatArray:
        """``dz/dt`` in ``mode`` (0 stuck, +-1 slipping) at ``omega`` [rad/s] (the kernel's
        ``state_derivative``, :mod:`stickslip.simulate.friction`, is tested equal)."""
        v_f, z_d, d_theta, m_s = (float(x) for x in z)
        rate_v_f = (omega - v_f) / self.memory_tau if self.memory_tau > 0.0 else 0.0
        rate_m_s = 0.0
        if mode == 0:
            rate_z_d, power = (self.dwell_gain - z_d) / self.dwell_tau, 0.0
        else:
            rate_z_d = -z_d / self.dwell_reset_tau
            power = float(self.slip_torque(omega, mode, theta, z)) * omega
            if self.memory_slip > 0.0:
                _, _, _, _, _, w_s = self._parts(theta, z)
                decay = float(stribeck_decay(omega, w_s, self.delta_sl))
                steady = self.T_cl + (self.T_sl + z_d - self.T_cl) * decay
                rate_m_s = (self.T_sl / self.memory_slip * abs(omega) / steady
                            * (decay - 1.0 - m_s))
        return np.array([rate_v_f, rate_z_d,
                         (power - self.thermal_h * d_theta) / self.thermal_C, rate_m_s])

    def after_pause(self, z: ArrayLike | None = None, pause: float = np.inf
                    ) -> tuple[float, ...]:
        """``z`` after ``pause`` [s] at rest from ``z`` (None: a long rest): the oil cools,
        the lag and a LuGre-type state settle, the dwell grows towards its limit."""
        d_theta = 0.0 if z is None else float(np.asarray(z, float)[2])
        cooling = np.exp(-self.thermal_h / self.thermal_C * pause) if self.thermal_h > 0 else 1.0
        dwell = self.dwell_gain * (1.0 - np.exp(-pause / self.dwell_tau))
        return (0.0, float(dwell), float(d_theta * cooling), 0.0)

    def at_breakaway(self, z: ArrayLike) -> tuple[float, ...]:
        """``z`` as a break-away leaves it: a LuGre-type memory from the static level (the
        kernel's ``breakaway_reset``, :mod:`stickslip.simulate.friction`)."""
        out = [float(x) for x in np.asarray(z, float)]
        if self.memory_slip > 0.0:
            out[3] = 0.0
        return tuple(out)

    def steady_states(self, omega: float) -> FloatArray:
        """``z`` in steady forward slip at ``omega > 0`` without thermal feedback:
        ``v_f = omega``, ``z_d = 0``, ``dTheta = 0``, ``m_s = S(omega) - 1``."""
        m_s = float(stribeck_decay(omega, self.omega_sl, self.delta_sl)) - 1.0
        return np.array([float(omega), 0.0, 0.0, m_s if self.memory_slip > 0.0 else 0.0])

    def periodic_states(self) -> tuple[int, ...]:
        """Indices into ``z`` of the states that act on the motion (``v_f`` with memory,
        ``z_d`` with dwell-time stiction, ``m_s`` with a LuGre-type memory): the unknowns a
        periodic orbit adds to its section
        (:mod:`stickslip.continuation.maps`). Without them the law is eq. (4) on every
        equilibrium (``T_c``), which the thresholds use.

        Raises ``ValueError`` where the law is outside what the continuation can follow:
        friction that depends on the lower disc's angle (the ripple: each cycle starts at
        another angle, so no orbit is periodic in the state) or thermal feedback (the
        equilibria's friction would depend on the oil's steady heating, which ``T_c`` leaves
        out)."""
        if self.ripple > 0.0:
            raise ValueError("the friction depends on the lower disc's angle (position "
                             "friction): a cycle is not periodic in the state")
        if self.thermal_beta > 0.0:
            raise ValueError("thermal feedback: the equilibria's friction depends on the "
                             "oil's heating")
        return tuple(i for i, on in enumerate((self.memory_tau > 0.0, self.dwell_gain > 0.0,
                                                False, self.memory_slip > 0.0)) if on)


def friction_torque(law: FrictionLaw, omega: ArrayLike) -> FloatArray:
    """Single-valued part of eq. (2): ``T_c(omega) sgn(omega)``; NaN at ``omega = 0``.

    At rest the torque is set-valued (``law.static_limits()``), so no single value is returned.
    """
    w = np.asarray(omega, dtype=float)
    out = law.T_c(w) * _sign(w)
    return np.where(w == 0.0, np.nan, out)


# Units of every parameter, in the paper's notation (Table 1).
UNITS: dict[str, str] = {
    "J_u": "kg m^2/rad",
    "k_m": "N m/V",
    "T_su": "N m",
    "dT_su": "N m",
    "b_u": "N m s/rad",
    "db_u": "N m s/rad",
    "k_theta": "N m/rad",
    "J_A": "kg m^2/rad",
    "T_sl": "N m",
    "T_cl": "N m",
    "omega_sl": "rad/s",
    "delta_sl": "-",
    "b_l": "N m s/rad",
    "c_theta": "N m s/rad",
}

DESCRIPTIONS: dict[str, str] = {
    "J_u": "moment of inertia of the upper disc",
    "k_m": "motor constant",
    "T_su": "static friction level, upper disc",
    "dT_su": "asymmetry of the static friction, upper disc (Delta T_su)",
    "b_u": "viscous friction, upper disc",
    "db_u": "asymmetry of the viscous friction, upper disc (Delta b_u)",
    "k_theta": "torsional stiffness of the string",
    "J_A": "moment of inertia of the lower disc",
    "T_sl": "static friction level, lower disc",
    "T_cl": "Coulomb friction level, lower disc",
    "omega_sl": "Stribeck velocity, lower disc",
    "delta_sl": "Stribeck shape parameter, lower disc",
    "b_l": "viscous friction, lower disc",
    "c_theta": "viscous damping in the string (not in the paper; 0 nominally)",
}


@dataclass(frozen=True, slots=True)
class Parameters:
    """A parameter set of model (1)-(4); units in :data:`UNITS`.

    Immutable: use :meth:`replace` for a modified copy. ``name`` identifies the set in outputs.
    """

    J_u: float
    k_m: float
    T_su: float
    dT_su: float
    b_u: float
    db_u: float
    k_theta: float
    J_A: float
    T_sl: float
    T_cl: float
    omega_sl: float
    delta_sl: float
    b_l: float
    c_theta: float = 0.0
    name: str = field(default="unnamed", compare=False)
    #: A lower-disc law other than eq. (4) (with its base fields equal to the set's), e.g. an
    #: extended model's :class:`ExtendedStribeck`; see :meth:`with_lower_friction`.
    lower_law: ExtendedStribeck | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for key in UNITS:
            value = getattr(self, key)
            if not np.isfinite(value):
                raise ValueError(f"parameter {key!r} must be finite, got {value!r}")
        for key in ("J_u", "J_A", "k_theta", "k_m", "omega_sl", "delta_sl"):
            if getattr(self, key) <= 0.0:
                raise ValueError(f"parameter {key!r} must be > 0, got {getattr(self, key)!r}")
        for key in ("T_sl", "T_cl", "b_l", "c_theta"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"parameter {key!r} must be >= 0, got {getattr(self, key)!r}")
        if abs(self.dT_su) > self.T_su:
            raise ValueError(
                f"|dT_su| = {abs(self.dT_su)} exceeds T_su = {self.T_su}: the upper static "
                "interval [-(T_su - dT_su), T_su + dT_su] would not contain 0"
            )
        if abs(self.db_u) > self.b_u:
            raise ValueError(f"|db_u| = {abs(self.db_u)} exceeds b_u = {self.b_u}")
        if self.lower_law is not None:
            stale = [key for key in _LOWER_FIELDS
                     if getattr(self.lower_law, key) != getattr(self, key)]
            if stale:
                raise ValueError(f"the lower law's {stale} differ from the parameter set's: "
                                 "use with_lower_friction")

    # -- friction laws -----------------------------------------------------------------------
    @property
    def upper_friction(self) -> AsymmetricCoulombViscous:
        """``T_fu`` (eq. 3)."""
        return AsymmetricCoulombViscous(self.T_su, self.dT_su, self.b_u, self.db_u)

    @property
    def lower_friction(self) -> StribeckViscous | ExtendedStribeck:
        """``T_fl`` (eq. 4, or the set's ``lower_law``)."""
        if self.lower_law is not None:
            return self.lower_law
        return StribeckViscous(self.T_sl, self.T_cl, self.omega_sl, self.delta_sl, self.b_l)

    def with_lower_friction(self, law: StribeckViscous | ExtendedStribeck) -> Parameters:
        """The set with ``law`` on the lower disc (its eq. 4 fields copied into the set)."""
        base = {key: float(getattr(law, key)) for key in _LOWER_FIELDS}
        extended = law if isinstance(law, ExtendedStribeck) else None
        return dataclasses.replace(self, **base, lower_law=extended)

    # -- (de)serialisation -------------------------------------------------------------------
    def replace(self, **changes: float | str) -> Parameters:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, float | str]:
        """Plain values, keyed by the paper's names, plus ``name``."""
        out: dict[str, float | str] = {"name": self.name}
        out.update({key: float(getattr(self, key)) for key in UNITS})
        return out

    def to_documented_dict(self) -> dict[str, object]:
        """``{name, parameters: {key: {value, unit, description}}}`` for results files."""
        return {
            "name": self.name,
            "parameters": {
                key: {"value": float(getattr(self, key)), "unit": UNITS[key],
                      "description": DESCRIPTIONS[key]}
                for key in UNITS
            },
        }

    @classmethod
    def from_dict(cls, data: dict[str, object], name: str | None = None) -> Parameters:
        """Accepts plain values or ``{value: ...}`` entries, flat or under ``parameters``."""
        body = data.get("parameters", data) if isinstance(data, dict) else data
        if not isinstance(body, dict):
            raise ValueError(f"parameter set must be a mapping, got {type(body).__name__}")
        unknown = set(body) - set(UNITS) - {"name"}
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {sorted(unknown)}; expected names: {sorted(UNITS)}"
            )
        values: dict[str, float] = {}
        for key in UNITS:
            if key not in body:
                if key == "c_theta":
                    continue
                raise ValueError(f"parameter set lacks {key!r} [{UNITS[key]}]")
            raw = body[key]
            raw = raw.get("value") if isinstance(raw, dict) else raw
            try:
                values[key] = float(raw)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise ValueError(f"parameter {key!r} is not a number: {raw!r}") from None
        set_name = name or str(data.get("name", "unnamed"))
        return cls(**values, name=set_name)

    def to_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_documented_dict(), indent=2) + "\n")

    def to_yaml(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def load(cls, path: str | Path) -> Parameters:
        """Read a parameter set from ``.json``, ``.yaml`` or ``.yml``."""
        path = Path(path)
        text = path.read_text()
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
        try:
            return cls.from_dict(data, name=None)
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None


#: The fields of eq. (4), shared by the lower laws and :class:`Parameters`.
_LOWER_FIELDS = ("T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")


#: Table 1 of the paper (20.5 N normal force at the brake, 25-30 degC, ondina oil 68).
NOMINAL = Parameters(
    J_u=0.4765,
    k_m=4.3228,
    T_su=0.37975,
    dT_su=-0.00575,
    b_u=2.4245,
    db_u=-0.0084,
    k_theta=0.0775,
    J_A=0.0414,
    T_sl=0.2781,
    T_cl=0.0473,
    omega_sl=1.4302,
    delta_sl=2.0575,
    b_l=0.0105,
    name="nominal",
)

PARAMETER_SETS: dict[str, Parameters] = {"nominal": NOMINAL}


def parameter_set(spec: str | dict[str, object], name: str | None = None) -> Parameters:
    """Resolve a config entry: a built-in name (``"nominal"``), a file path, or a mapping.

    A mapping may hold ``base`` (a built-in name) plus overrides of individual parameters.
    """
    if isinstance(spec, str):
        if spec in PARAMETER_SETS:
            p = PARAMETER_SETS[spec]
            return p if name is None else p.replace(name=name)
        return Parameters.load(spec).replace(name=name or Path(spec).stem)
    if isinstance(spec, dict):
        spec = dict(spec)
        base = spec.pop("base", None)
        if base is not None:
            if base not in PARAMETER_SETS:
                raise ValueError(
                    f"unknown base parameter set {base!r}; known: {list(PARAMETER_SETS)}"
                )
            merged = PARAMETER_SETS[str(base)].to_dict()
            merged.pop("name")  # a modified set is not the base set
            merged.update(spec)
            spec = merged
        return Parameters.from_dict(spec, name=name or str(spec.get("name", "unnamed")))
    raise ValueError(f"cannot read a parameter set from {spec!r}")
