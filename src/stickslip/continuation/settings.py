"""The settings of the continuation: range, resolution and tolerances of a bifurcation diagram
(config block ``continuation``, ``config/README.md``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

#: Keys of the config block ``continuation`` that are not :class:`ContinuationSettings`: the
#: friction variants to compute (:mod:`stickslip.continuation.variants`) and the voltages at which
#: the report compares their amplitudes.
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
        """The settings as ``points.json`` records them (``seeds`` a list)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}
