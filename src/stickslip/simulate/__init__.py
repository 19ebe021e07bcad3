"""Exact event-driven simulation of the Filippov system (1)-(4).

Each disc is in one of three modes: slipping forwards (+1), slipping backwards (-1) or sticking
(0). While a disc slips, its friction is the single-valued slip branch of its law; while it
sticks, its velocity is exactly zero and its friction is whatever torque keeps it at rest (the
*required* static torque, from the equations of motion with ``d omega / dt = 0``). A sticking
disc stays stuck while that torque lies in its static interval ``[-T_c(0-), T_c(0+)]`` (eq. 2).
Mode switches are events located on the integrator's dense output to machine precision: a
slipping disc reaching ``omega = 0`` (it sticks if its required torque lies in the static
interval, otherwise it reverses), a sticking disc whose required torque leaves the interval (it
breaks away in that direction), and steps of the piecewise-constant voltage ``u(t)``
(integration stops exactly at each step). There is no smoothing or regularisation of the
friction: the discontinuity is handled exactly (the "switch model" idea of Leine & Nijmeijer,
ref. [28] of the paper, without its stiction band).

Integrator: Dormand-Prince 8(5,3) with its 7th-order dense output and scipy's step-size control
(same coefficients and error norm as ``scipy.integrate.solve_ivp(method="DOP853")``), compiled
with numba and cached on disk, so the compile cost is paid once per machine; :func:`warm_up`
triggers it.

The modules, from the user's side down to the compiled kernel:

- :mod:`.simulation`: :func:`simulate` (samples at given times), :class:`SimulationResult`,
  the default step limit :func:`stable_max_step`, :func:`warm_up`;
- :mod:`.flows`: :func:`flow` (integration to an event: the n-th mode switch of a kind, the
  n-th crossing of a :class:`PoincareSection`), :class:`FlowResult`: the building block of
  shooting (:mod:`stickslip.continuation`);
- :mod:`.state`: :class:`VoltageSchedule`, :class:`State`, the initial modes;
- :mod:`.reference`: the same event logic on ``solve_ivp`` (``method="solve_ivp"``);
- the kernel: :mod:`.layout` (the state vector and everything the kernel is given and returns,
  by name), :mod:`.driver` (the integration loop and its entry point :func:`integrate`),
  :mod:`.dop853` (one step, its error norm, the dense output) with :mod:`.tableau` (the
  coefficients), :mod:`.events` (event location), :mod:`.modes` (the mode logic),
  :mod:`.dynamics` (eq. 1 in the current modes), :mod:`.friction` (the laws' compiled copies,
  their parameter slots by name) and :mod:`.jit` (compilation and the cache guard).

Adding a friction law: see :mod:`.friction`.
"""

from .driver import integrate
from .flows import FlowResult, PoincareSection, flow
from .layout import DISC_NAMES, MODE_NAMES, Events, KernelModel, KernelOutput
from .simulation import (
    SimulationResult,
    max_step_from_rates,
    simulate,
    stable_max_step,
    warm_up,
)
from .state import State, VoltageSchedule

__all__ = [
    "DISC_NAMES", "MODE_NAMES", "Events", "FlowResult", "KernelModel", "KernelOutput",
    "PoincareSection", "SimulationResult", "State", "VoltageSchedule", "flow", "integrate",
    "max_step_from_rates", "simulate", "stable_max_step", "warm_up",
]
