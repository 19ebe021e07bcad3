"""What the compiled kernel is given and what it returns, in one place.

The kernel (:mod:`.driver` and the pieces it calls) is numba code, so it takes arrays and
scalars rather than Python objects. They are packed here, under names:

State vector (``n = 4 + nz_u + nz_l + 2``)::

    [alpha, omega_u, omega_l, theta_u, z_u..., z_l..., W_motor, W_dissipated]

``alpha = theta_l - theta_u`` [rad], the disc velocities [rad/s], the upper disc's angle
[rad]; ``z_u``/``z_l`` the internal states of the friction laws (none for the paper's laws;
they start at ``laws[disc, LAW_Z_OFFSET]``); ``W_motor``, ``W_dissipated`` the work done by
the motor and the energy dissipated by friction and string damping since the start [J],
quadratures left out of the error control (the last :data:`N_QUADRATURES` entries). The
velocity of disc ``d`` is ``y[OMEGA_U + d]``.

:class:`KernelModel`: the equations (1)-(4) to integrate, two arrays: ``laws[disc, LAW_KIND]``
(the law's ``kernel_kind``), ``laws[disc, LAW_Z_OFFSET]`` (where its states start) and
``laws[disc, LAW_N_STATES]``; ``params[disc]`` the law's ``kernel_params()`` (slots named in
:mod:`.friction`, e.g. ``params[LOWER, ES_THERMAL_BETA]``) and ``params[MECH, MECH_J_U]`` ...
``params[MECH, MECH_C_THETA]`` the inertias, stiffness, motor constant and string damping.
Few arrays, because every array a compiled call passes costs reference counting.

:class:`Control`: the interval and the integrator's settings (``t0``, ``t_end`` [s], ``rtol``,
``atol``, ``max_step`` [s], ``max_steps``, ``switch_capacity``: the size of the mode-switch
buffer; :func:`.driver.integrate` retries with a larger one when it fills).

:class:`Events`: what stops a run early and what it tracks (:func:`stickslip.simulate.flow`):
``stop_switch[STOP_COUNT, STOP_DISC, STOP_FROM, STOP_TO]`` (stop right after the count-th
switch of that disc from that mode to that mode; count <= 0: never), the Poincare
:class:`Section` ``sigma(y) = c . y + e . f(y) - level`` (stop at its ``count``-th upward
crossing; 0: none), ``t_skip`` [s] (no stop counts before
``t0 + t_skip``), ``switching[disc]`` (0 holds the disc's mode: no switch events) and
``track`` (state components whose minimum and maximum are returned).

:class:`KernelOutput`: the status (:data:`OK` ...), the samples ``y`` (one row per ``t_eval``)
and ``modes`` at them, the mode switches (``switch_t``, ``switch_disc``, ``switch_from``,
``switch_to``), the cost (``n_steps``, ``n_rejected``, ``n_rhs``), where the run ended
(``t``, ``y_final``, ``modes_final``), why (:data:`STOP_END` ...) and the ``extrema`` of the
tracked components (one row ``(min, max)`` each).

numba treats the module-level integer constants below as compile-time constants, so a named
slot costs nothing over a literal index.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ..model import AsymmetricCoulombViscous, FrictionLaw, Parameters, StribeckViscous

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# -- the state vector ---------------------------------------------------------------------------
ALPHA, OMEGA_U, OMEGA_L, THETA_U = 0, 1, 2, 3
#: Index of the first friction state (the upper disc's, then the lower disc's).
Z_START = 4
#: ``W_motor`` and ``W_dissipated``, at ``n - 2`` and ``n - 1``.
N_QUADRATURES = 2

# -- discs and modes ----------------------------------------------------------------------------
UPPER, LOWER = 0, 1
DISC_NAMES = ("upper", "lower")
#: A disc's mode: slipping backwards, sticking, slipping forwards.
SLIP_BACKWARD, STICK, SLIP_FORWARD = -1, 0, 1
MODE_NAMES = {SLIP_BACKWARD: "slip-", STICK: "stick", SLIP_FORWARD: "slip+"}

# -- the model: KernelModel.laws[disc, ...] and KernelModel.params[row, ...] ----------------------
LAW_KIND, LAW_Z_OFFSET, LAW_N_STATES = 0, 1, 2
#: The row of ``params`` after the two laws' rows (UPPER, LOWER): the parameters of eq. (1).
MECH = 2
#: The parameters of eq. (1) the kernel reads, in the order of their slots in ``params[MECH]``.
MECH_FIELDS = ("J_u", "J_A", "k_theta", "k_m", "c_theta")
MECH_J_U, MECH_J_A, MECH_K_THETA, MECH_K_M, MECH_C_THETA = range(len(MECH_FIELDS))

# -- Events.stop_switch[...] ----------------------------------------------------------------------
STOP_COUNT, STOP_DISC, STOP_FROM, STOP_TO = 0, 1, 2, 3

# -- status codes and stop reasons --------------------------------------------------------------
OK, MAX_STEPS, STEP_TOO_SMALL, SWITCH_CAPACITY = 0, 1, 2, 3
STATUS_MESSAGES = {
    OK: "The solver successfully reached the end of the integration interval.",
    MAX_STEPS: "Maximum number of steps reached.",
    STEP_TOO_SMALL: "Required step size is less than spacing between numbers.",
    SWITCH_CAPACITY: "Mode-switch buffer full: the modes chatter (switches pile up towards one "
                     "instant).",
}
STOP_END, STOP_SWITCH, STOP_SECTION = 0, 1, 2
STOP_NAMES = {STOP_END: "t_end", STOP_SWITCH: "switch", STOP_SECTION: "section"}


class KernelModel(NamedTuple):
    """The model the kernel integrates (see the module docstring for the slots)."""

    laws: IntArray
    params: FloatArray

    @classmethod
    def from_laws(cls, mech: Mapping[str, float], upper: FrictionLaw,
                  lower: FrictionLaw) -> KernelModel:
        """Pack the parameters of eq. (1) (``mech``, keyed by :data:`MECH_FIELDS`; ``c_theta``
        defaults to 0) and the two friction laws."""
        packed = [upper.kernel_params(), lower.kernel_params(),
                  [mech.get(name, 0.0) if name == "c_theta" else mech[name]
                   for name in MECH_FIELDS]]
        params = np.zeros((3, max(len(p) for p in packed)))
        for row, values in zip((UPPER, LOWER, MECH), packed, strict=True):
            params[row, : len(values)] = values
        laws = np.zeros((2, 3), dtype=np.int64)
        laws[:, LAW_KIND] = upper.kernel_kind, lower.kernel_kind
        laws[:, LAW_N_STATES] = upper.n_states, lower.n_states
        laws[:, LAW_Z_OFFSET] = Z_START, Z_START + upper.n_states
        return cls(laws, params)

    @classmethod
    def from_parameters(cls, params: Parameters, upper: FrictionLaw,
                        lower: FrictionLaw) -> KernelModel:
        """A parameter set's eq. (1) with the given friction laws."""
        return cls.from_laws({name: getattr(params, name) for name in MECH_FIELDS}, upper,
                             lower)

    @classmethod
    def paper(cls, values: Mapping[str, float]) -> KernelModel:
        """The paper's model, eqs. (1)-(4), from parameter values by name (Table 1's names;
        ``c_theta`` defaults to 0), without the checks of :class:`~stickslip.model.Parameters`
        (an optimiser may try any values)."""
        v = values
        return cls.from_laws(v, AsymmetricCoulombViscous(v["T_su"], v["dT_su"], v["b_u"],
                                                         v["db_u"]),
                             StribeckViscous(v["T_sl"], v["T_cl"], v["omega_sl"],
                                             v["delta_sl"], v["b_l"]))


class Control(NamedTuple):
    """The interval [s] and the integrator's settings (see the module docstring)."""

    t0: float
    t_end: float
    rtol: float
    atol: float
    max_step: float
    max_steps: int
    switch_capacity: int


class Section(NamedTuple):
    """A Poincare section ``sigma(y) = c . y + e . f(y) - level``, crossed upwards; the run
    stops at the ``count``-th crossing (0: no section)."""

    c: FloatArray
    e: FloatArray
    level: float
    count: int


class Events(NamedTuple):
    """Stops, held modes and tracked extrema (see the module docstring)."""

    stop_switch: IntArray
    section: Section
    t_skip: float
    switching: IntArray
    track: IntArray

    @classmethod
    def none(cls, n: int) -> Events:
        """No stop before ``t_end``, both discs free to switch, nothing tracked."""
        return cls(np.zeros(4, dtype=np.int64), Section(np.zeros(n), np.zeros(n), 0.0, 0), 0.0,
                   np.ones(2, dtype=np.int64), np.zeros(0, dtype=np.int64))


class KernelOutput(NamedTuple):
    """What a kernel run returns (see the module docstring)."""

    status: int
    y: FloatArray
    modes: npt.NDArray[np.int8]
    switch_t: FloatArray
    switch_disc: npt.NDArray[np.int8]
    switch_from: npt.NDArray[np.int8]
    switch_to: npt.NDArray[np.int8]
    n_steps: int
    n_rejected: int
    n_rhs: int
    t: float
    y_final: FloatArray
    modes_final: IntArray
    stop_reason: int
    extrema: FloatArray


class SwitchLog(NamedTuple):
    """The mode switches of a run, in order: time [s], disc, mode before and after."""

    t: FloatArray
    disc: npt.NDArray[np.int8]
    from_mode: npt.NDArray[np.int8]
    to_mode: npt.NDArray[np.int8]


class Workspace(NamedTuple):
    """The driver's scratch arrays for one step (``n`` the state's size).

    ``y`` the state at the step's start (and, after the step, at its end), ``y_new`` the step's
    end, ``fb[0]``/``fb[1]`` the rates there, ``K`` (16 x n) the stages, ``F`` (7 x n) the
    dense output's coefficients, ``ytmp``/``ftmp[0]`` a state and rate to evaluate at,
    ``y_hi``/``f_hi[0]`` the state and rate at the end of the step's valid part (up to an
    event). The pieces on the hot path take the arrays they need (see :mod:`.jit`).
    """

    y: FloatArray
    y_new: FloatArray
    fb: FloatArray
    K: FloatArray
    F: FloatArray
    ytmp: FloatArray
    ftmp: FloatArray
    y_hi: FloatArray
    f_hi: FloatArray


class DenseOutput(NamedTuple):
    """What the event location needs of a step: its start ``y``, its dense output's
    coefficients ``F``, and a state and rate to evaluate at (``ytmp``, ``ftmp[0]``)."""

    y: FloatArray
    F: FloatArray
    ytmp: FloatArray
    ftmp: FloatArray
