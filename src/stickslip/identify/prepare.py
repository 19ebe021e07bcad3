"""One run prepared for identification (:class:`Prepared`): each disc's encoder quantum, stick
phases and velocities, and the voltage as steps (:mod:`stickslip.signals`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..logs import Run
from ..signals import (
    counts,
    encoder_quantum,
    increments,
    rest_mask,
    sample_interval,
    velocity,
    window_samples,
)
from .settings import IdentificationSettings

FloatArray = npt.NDArray[np.float64]

#: The quantum assumed for a disc that never moves in a run [rad] (a 10^4 counts/rev encoder:
#: finer than any set-up's, so no motion is read into the dither of a real one).
STILL_QUANTUM = 2 * np.pi / 1e4


def run_quantum(theta: FloatArray) -> float:
    """The encoder's resolution [rad] read from one run: the largest ``q`` of which 99 % of the
    angle increments are whole multiples within 0.02 steps, unrefined
    (:func:`stickslip.signals.encoder_quantum`); the smallest increment when none fits (not a
    quantised signal), :data:`STILL_QUANTUM` without any."""
    moves = increments(theta)
    if moves.size == 0:
        return STILL_QUANTUM
    q = encoder_quantum(moves, tolerance=0.02, refine=None)
    return float(np.min(moves)) if q is None else q


def stick_mask(t: FloatArray, theta: FloatArray, quantum: float, min_duration: float
               ) -> npt.NDArray[np.bool_]:
    """Samples at which the disc is at rest: within one encoder count over some whole window of
    ``min_duration`` (at least 3 samples) in the record that contains the sample (so a count
    flickering at rest does not break a stick phase)."""
    m = max(3, int(math.ceil(min_duration / sample_interval(t))))
    return rest_mask(counts(theta, quantum), m, 1.0, partial_windows=False)


def slip_velocity(t: FloatArray, theta: FloatArray, rest: npt.NDArray[np.bool_],
                  window_s: float) -> FloatArray:
    """Savitzky-Golay velocity [rad/s] within each slip phase over ``window_s`` [s] (exactly 0
    at rest; a lone slipping sample 0, short phases by differences against the log's own
    times)."""
    dt = sample_interval(t)
    return velocity(theta, dt, window_samples(window_s, dt), rest, times=t, lone="zero")


@dataclass(frozen=True, slots=True)
class Prepared:
    """One run, prepared: stick masks, velocities and the voltage as steps.

    ``t`` [s], ``u`` [V], ``theta_*`` [rad] as logged; ``omega_*`` [rad/s] estimated within the
    slip phases; ``rest_*`` the stick masks; ``quantum_*`` the encoder steps [rad]; the voltage
    as steps ``u_values`` [V] from ``u_times`` [s] on.
    """

    condition: str
    run: str
    t: FloatArray
    u: FloatArray
    theta_u: FloatArray
    theta_l: FloatArray
    omega_u: FloatArray
    omega_l: FloatArray
    rest_u: npt.NDArray[np.bool_]
    rest_l: npt.NDArray[np.bool_]
    quantum_u: float
    quantum_l: float
    u_times: FloatArray
    u_values: FloatArray

    @property
    def alpha(self) -> FloatArray:
        """The string's twist ``theta_l - theta_u`` [rad]."""
        return self.theta_l - self.theta_u


def prepare_run(condition: str, run: Run, settings: IdentificationSettings) -> Prepared:
    """:class:`Prepared` of one run of ``condition``, with the settings' ``stick_min_s`` and
    ``velocity_window_s``."""
    t = np.asarray(run.t, float)
    q_u, q_l = run_quantum(run.theta_u), run_quantum(run.theta_l)
    rest_u = stick_mask(t, run.theta_u, q_u, settings.stick_min_s)
    rest_l = stick_mask(t, run.theta_l, q_l, settings.stick_min_s)
    change = np.flatnonzero(np.diff(run.u) != 0.0) + 1
    starts = np.concatenate([[0], change])
    return Prepared(
        condition, run.run, t, np.asarray(run.u, float), np.asarray(run.theta_u, float),
        np.asarray(run.theta_l, float),
        slip_velocity(t, run.theta_u, rest_u, settings.velocity_window_s),
        slip_velocity(t, run.theta_l, rest_l, settings.velocity_window_s), rest_u, rest_l, q_u,
        q_l, t[starts].copy(), np.asarray(run.u, float)[starts].copy(),
    )
