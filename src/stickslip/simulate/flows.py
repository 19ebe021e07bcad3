"""Flows to an event: :func:`flow` integrates until the n-th mode switch of a given kind or the
n-th crossing of a :class:`PoincareSection`, and returns the state there (:class:`FlowResult`).

The building block of shooting (:mod:`stickslip.continuation`): the same kernel as
:func:`stickslip.simulate.simulate`, stopped at an *event* instead of a time, e.g. the lower
disc's forward break-away, or the n-th upward crossing of a hyperplane or of a component's
rate (its extrema), located on the dense output like the mode switches; optionally with a
disc's mode held (its slip branch continued through ``omega = 0``) and with the exact minimum
and maximum of chosen components.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model import FrictionLaw, Parameters
from .driver import integrate
from .layout import (
    ALPHA,
    DISC_NAMES,
    LOWER,
    MODE_NAMES,
    OK,
    OMEGA_L,
    OMEGA_U,
    STATUS_MESSAGES,
    STOP_COUNT,
    STOP_DISC,
    STOP_FROM,
    STOP_NAMES,
    STOP_TO,
    THETA_U,
    UPPER,
    Z_START,
    Events,
    KernelModel,
    Section,
)
from .simulation import stable_max_step
from .state import (
    State,
    VoltageSchedule,
    friction_laws,
    initial_modes,
    state_from_vector,
    state_vector,
)

FloatArray = npt.NDArray[np.float64]

_COMPONENTS = {"alpha": ALPHA, "omega_u": OMEGA_U, "omega_l": OMEGA_L, "theta_u": THETA_U}
_NO_SAMPLES = np.empty(0, dtype=np.float64)


def _component_index(name: str, laws) -> int:
    """Index of a named state component: ``alpha, omega_u, omega_l, theta_u``, or the friction
    states ``z_u0, z_u1, ...``, ``z_l0, ...``."""
    if name in _COMPONENTS:
        return _COMPONENTS[name]
    for disc, prefix in ((UPPER, "z_u"), (LOWER, "z_l")):
        if name.startswith(prefix) and name[len(prefix):].isdigit():
            i = int(name[len(prefix):])
            if i < laws[disc].n_states:
                return Z_START + (laws[0].n_states if disc == LOWER else 0) + i
    raise ValueError(
        f"unknown state component {name!r}; expected one of {sorted(_COMPONENTS)} or a friction "
        f"state z_u<i> (i < {laws[0].n_states}) / z_l<i> (i < {laws[1].n_states})"
    )


@dataclass(frozen=True, slots=True)
class PoincareSection:
    """The hypersurface ``sigma(x) = sum_i c_i x_i + sum_i e_i dx_i/dt - level = 0``, crossed
    upwards (``sigma`` from < 0 to >= 0).

    ``state`` and ``rate`` are ``(component, coefficient)`` pairs (``c`` and ``e``), components
    named as in :func:`flow`'s ``track``; the rate ``dx/dt`` is that of the current modes. With
    ``rate`` only, the section is where a component's rate vanishes: :meth:`minimum` and
    :meth:`maximum`. The level is in the units of the combination.
    """

    state: tuple[tuple[str, float], ...] = ()
    rate: tuple[tuple[str, float], ...] = ()
    level: float = 0.0

    @classmethod
    def hyperplane(cls, coefficients: dict[str, float], level: float = 0.0) -> PoincareSection:
        """``sum c_i x_i = level``, crossed with ``sum c_i x_i`` increasing."""
        return cls(state=tuple(coefficients.items()), level=float(level))

    @classmethod
    def minimum(cls, component: str) -> PoincareSection:
        """Local minima of ``component``: its rate crosses 0 upwards."""
        return cls(rate=((component, 1.0),))

    @classmethod
    def maximum(cls, component: str) -> PoincareSection:
        """Local maxima of ``component``: its rate crosses 0 downwards."""
        return cls(rate=((component, -1.0),))

    def vectors(self, laws, n: int) -> tuple[FloatArray, FloatArray]:
        c = np.zeros(n)
        e = np.zeros(n)
        for name, coef in self.state:
            c[_component_index(name, laws)] += float(coef)
        for name, coef in self.rate:
            e[_component_index(name, laws)] += float(coef)
        return c, e


@dataclass(frozen=True, slots=True)
class FlowResult:
    """Where :func:`flow` stopped, and what happened on the way.

    ``t`` [s] and ``state`` (with the modes in force after the stop) at the stop; ``stopped_by``
    is ``"switch"``, ``"section"`` or ``"t_end"``. ``switch_t`` [s], ``switch_disc`` (0 upper,
    1 lower), ``switch_from``, ``switch_to``: every mode switch on the way, as in
    :attr:`SimulationResult.switches`. ``extrema[name] = (min, max)`` of each tracked component
    over ``[t0, t]``, exact to the integration tolerance (located at the zeros of its rate on
    the dense output). ``initial_modes``: the modes at ``t0``.
    """

    t0: float
    t: float
    state: State
    stopped_by: str
    switch_t: FloatArray
    switch_disc: npt.NDArray[np.int8]
    switch_from: npt.NDArray[np.int8]
    switch_to: npt.NDArray[np.int8]
    extrema: dict[str, tuple[float, float]]
    initial_modes: tuple[int, int]
    n_steps: int
    n_rhs: int
    success: bool
    message: str

    def stick_time(self, disc: str = "lower") -> float:
        """Time [s] that ``disc`` spent sticking (mode 0) in ``[t0, t]``."""
        d = DISC_NAMES.index(disc)
        mode, since, total = self.initial_modes[d], self.t0, 0.0
        for t_s, disc_s, to in zip(self.switch_t, self.switch_disc, self.switch_to, strict=True):
            if disc_s != d:
                continue
            if mode == 0:
                total += t_s - since
            mode, since = int(to), t_s
        if mode == 0:
            total += self.t - since
        return total


def flow(
    params: Parameters,
    u: VoltageSchedule | float,
    initial: State,
    *,
    t_end: float,
    t0: float = 0.0,
    stop_switch: tuple[str, int, int] | None = None,
    switch_count: int = 1,
    section: PoincareSection | None = None,
    section_count: int = 1,
    t_skip: float = 0.0,
    hold: tuple[str, ...] = (),
    track: tuple[str, ...] = ("omega_u", "omega_l"),
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float | None = None,
    max_steps: int = 50_000_000,
    upper: FrictionLaw | None = None,
    lower: FrictionLaw | None = None,
) -> FlowResult:
    """Integrate model (1)-(4) exactly, as :func:`simulate`, from ``initial`` at ``t0`` until an
    event: the basis of shooting (Poincare and break-away maps, :mod:`stickslip.continuation`).

    Parameters
    ----------
    params, u, initial, rtol, atol, max_step, upper, lower
        As for :func:`simulate`.
    t_end : float
        Latest stop [s]; reached only if no stop event occurs before.
    stop_switch : (disc, from_mode, to_mode), optional
        Stop right after the ``switch_count``-th such mode switch, e.g. ``("lower", 0, 1)``, the
        lower disc's forward break-away. The returned state is the state at the switch, with the
        new mode.
    section : PoincareSection, optional
        Stop at its ``section_count``-th upward crossing (located on the dense output).
    t_skip : float
        Stop events in ``[t0, t0 + t_skip)`` are not counted [s] (so that a start on the section
        or at a switch is not taken for a return).
    hold : tuple of {"upper", "lower"}
        Discs whose mode is held: no switch events, a slipping disc follows its smooth slip
        branch through ``omega = 0`` (a "virtual" flow, used to continue orbits through grazing).
    track : tuple of str
        Components whose minimum and maximum are returned (``alpha``, ``omega_u``, ``omega_l``,
        ``theta_u``, friction states ``z_u0...``, ``z_l0...``).

    Returns
    -------
    FlowResult
    """
    schedule = VoltageSchedule.of(u)
    if not t_end >= t0:
        raise ValueError(f"t_end = {t_end} must not lie before t0 = {t0}")
    unknown = set(hold) - set(DISC_NAMES)
    if unknown:
        raise ValueError(f"hold names discs {sorted(unknown)}; expected 'upper' and/or 'lower'")
    laws = friction_laws(params, upper, lower)
    if max_step is None:
        max_step = stable_max_step(params, *laws)
    modes0 = initial_modes(params, laws, initial, float(schedule(t0)))
    for disc, given in ((UPPER, initial.mode_u), (LOWER, initial.mode_l)):
        if DISC_NAMES[disc] in hold and given is not None:  # a held disc keeps its given mode
            modes0 = (given, modes0[1]) if disc == UPPER else (modes0[0], given)
    y0 = state_vector(initial, laws)
    n = y0.shape[0]
    stop = np.zeros(4, dtype=np.int64)
    if stop_switch is not None:
        disc, from_mode, to_mode = stop_switch
        if disc not in DISC_NAMES or from_mode not in MODE_NAMES or to_mode not in MODE_NAMES:
            raise ValueError(
                f"stop_switch must be (disc, from_mode, to_mode) with disc in {DISC_NAMES} and "
                f"modes in (-1, 0, 1), got {stop_switch!r}"
            )
        stop[STOP_COUNT] = max(int(switch_count), 1)
        stop[STOP_DISC] = DISC_NAMES.index(disc)
        stop[STOP_FROM], stop[STOP_TO] = from_mode, to_mode
    if section is not None:
        sec_c, sec_e = section.vectors(laws, n)
        sec_d, sec_count = float(section.level), max(int(section_count), 1)
    else:
        sec_c, sec_e, sec_d, sec_count = np.zeros(n), np.zeros(n), 0.0, 0
    events = Events(
        stop_switch=stop, section=Section(sec_c, sec_e, sec_d, sec_count), t_skip=float(t_skip),
        switching=np.array([0 if name in hold else 1 for name in DISC_NAMES], dtype=np.int64),
        track=np.array([_component_index(name, laws) for name in track], dtype=np.int64),
    )
    out = integrate(KernelModel.from_parameters(params, *laws), y0, modes0, schedule.times,
                    schedule.values, _NO_SAMPLES, t0=t0, t_end=t_end, rtol=rtol, atol=atol,
                    max_step=max_step, max_steps=max_steps, switch_capacity=256, events=events)
    return FlowResult(
        t0=float(t0), t=float(out.t), state=state_from_vector(out.y_final, out.modes_final, laws),
        stopped_by=STOP_NAMES[int(out.stop_reason)], switch_t=out.switch_t,
        switch_disc=out.switch_disc, switch_from=out.switch_from, switch_to=out.switch_to,
        extrema={name: (float(out.extrema[k, 0]), float(out.extrema[k, 1]))
                 for k, name in enumerate(track)},
        initial_modes=(int(modes0[0]), int(modes0[1])), n_steps=int(out.n_steps),
        n_rhs=int(out.n_rhs), success=out.status == OK,
        message=STATUS_MESSAGES[int(out.status)],
    )
