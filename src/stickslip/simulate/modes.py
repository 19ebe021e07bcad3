"""The mode logic: which mode a disc takes after an event or a voltage step.

Each disc is slipping forwards (+1), backwards (-1) or sticking (0) (:mod:`.layout`). A
mode switch is an event of :mod:`.events` (a switch function crossing zero) or a step of the
voltage, and it is resolved here from the required static torque ``T_req``
(:func:`.dynamics.required_torque`) and the static interval ``[lo, hi]`` of eq. (2):

- a slipping disc reaching ``omega = 0`` has its velocity set to exactly 0; it sticks if
  ``lo <= T_req <= hi``, else static friction cannot hold it and it reverses
  (:func:`resolve_mode`);
- a sticking disc whose ``T_req`` left the interval breaks away on the side it left
  (``T_req > hi``: forwards, ``T_req < lo``: backwards);
- at a voltage step the sticking discs' required torques jump: each breaks away if its
  ``T_req`` now lies outside the interval (:func:`switches_at_voltage_step`).

At every break-away a law's states may restart (:func:`.friction.breakaway_reset`: a
LuGre-type memory from the static level).

A disc whose mode is held (``Events.switching[disc] = 0``) has no switch events. Every switch
is appended to the run's :class:`.layout.SwitchLog`.
"""

from __future__ import annotations

from .dynamics import disc_static_limits, required_torque
from .friction import breakaway_reset
from .jit import kernel_inline
from .layout import LAW_KIND, LAW_Z_OFFSET, OMEGA_U


@kernel_inline
def resolve_mode(laws, params, disc, y, u):
    """Mode of a disc at rest (``omega = 0``): stick if the required torque is admissible,
    else slip on the side it left."""
    lo, hi = disc_static_limits(laws, params, disc, y)
    T_req = required_torque(params, disc, y, u)
    if T_req > hi:
        return 1
    if T_req < lo:
        return -1
    return 0


@kernel_inline
def mode_after_event(model, disc, old, y, u):
    """The mode of ``disc`` after its switch event (from mode ``old``) at the state ``y``; a disc
    that reached rest has its velocity in ``y`` set to exactly 0."""
    laws, params = model
    if old != 0:
        # Reached zero velocity: stick, or reverse if static friction cannot hold it.
        y[OMEGA_U + disc] = 0.0
        return resolve_mode(laws, params, disc, y, u)
    # Break-away: the required torque left the static interval on one side.
    lo, hi = disc_static_limits(laws, params, disc, y)
    T_req = required_torque(params, disc, y, u)
    breakaway_reset(laws[disc, LAW_KIND], params, disc, y, laws[disc, LAW_Z_OFFSET])
    return 1 if T_req - hi >= lo - T_req else -1


@kernel_inline
def record_switch(log, n_sw, t, disc, old, new):
    """Append the switch of ``disc`` from ``old`` to ``new`` at ``t`` [s] to ``log`` (holding
    ``n_sw``); returns the new count, or -1 if the log is full."""
    if n_sw >= log.t.shape[0]:
        return -1
    log.t[n_sw] = t
    log.disc[n_sw] = disc
    log.from_mode[n_sw] = old
    log.to_mode[n_sw] = new
    return n_sw + 1


@kernel_inline
def switches_at_voltage_step(model, events, y, u, mode, log, n_sw, t):
    """Break-aways of the sticking (and not held) discs at a voltage step to ``u`` [V] at ``t``;
    updates ``mode`` and ``log``, returns the switch count or -1 if the log is full."""
    for disc in range(2):
        if mode[disc] == 0 and events.switching[disc] != 0:
            new = resolve_mode(model.laws, model.params, disc, y, u)
            if new != 0:
                breakaway_reset(model.laws[disc, LAW_KIND], model.params, disc, y,
                                model.laws[disc, LAW_Z_OFFSET])
                n_sw = record_switch(log, n_sw, t, disc, 0, new)
                if n_sw < 0:
                    return -1
                mode[disc] = new
    return n_sw
