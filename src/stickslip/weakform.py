"""The weak form of the equations of motion (1): test functions, windows and the windowed
integrals of a run, shared by identification (:mod:`stickslip.identify`, stage 1) and the
diagnosis (:mod:`stickslip.discrepancy`).

Each equation of motion is multiplied by a smooth test function ``phi`` supported on a window
inside one slip phase and integrated; integration by parts moves the derivatives onto
``phi``, so that accelerations and velocities never have to be estimated from the quantised
encoder angles::

    int J w' phi dt = J int theta phi'' dt,        int b w phi dt = -b int theta phi' dt

with ``phi = (1 - s^2)^3`` on a window of ``m`` samples (``s`` from -1 to 1), so that ``phi``
and ``phi'`` vanish at its ends (:func:`phi_and_derivatives`). The integrals are trapezoidal
sums, but the voltage's: it is held over each sample interval (a DAC), so ``int u phi`` takes
the zero-order-hold weights (:func:`zoh_weights`). Windows lie inside the slip phases of one disc,
clear of their ends, and never hold a velocity reversal (:func:`window_spans`);
:func:`run_windows` gives the integrals of every window of one run and disc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import sliding_window_view

from .signals import intervals, sample_interval, window_samples

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

__all__ = ["RunWindows", "SlipRecord", "phi_and_derivatives", "run_windows", "window_length",
           "window_spans", "zoh_weights"]

#: Fewest samples of a weak-form window: the test function and its derivatives need a few
#: samples to be resolved.
MIN_WINDOW = 9


class SlipRecord(Protocol):
    """What the weak form reads of a run (:class:`stickslip.identify.Prepared` is one): sample
    times ``t`` [s], voltage ``u`` [V], the discs' angles ``theta_*`` [rad], velocity
    estimates ``omega_*`` [rad/s] and rest masks ``rest_*``, and the string's twist
    ``alpha = theta_l - theta_u`` [rad]."""

    t: FloatArray
    u: FloatArray
    theta_u: FloatArray
    theta_l: FloatArray
    omega_u: FloatArray
    omega_l: FloatArray
    rest_u: npt.NDArray[np.bool_]
    rest_l: npt.NDArray[np.bool_]

    @property
    def alpha(self) -> FloatArray: ...


def _disc(r: SlipRecord, disc: str) -> tuple[FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """Angle, velocity and rest mask of the ``"upper"`` or ``"lower"`` disc."""
    if disc == "upper":
        return r.theta_u, r.omega_u, r.rest_u
    return r.theta_l, r.omega_l, r.rest_l


def phi_and_derivatives(n: int, dt: float
                        ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The test function ``phi = (1 - s^2)^3`` over ``n`` samples ``dt`` [s] apart, its first
    and second time derivatives [1/s, 1/s^2], and the trapezoidal quadrature weights [s]."""
    s = np.linspace(-1.0, 1.0, n)
    h = 0.5 * (n - 1) * dt
    one = 1.0 - s * s
    phi = one**3
    d1 = -6.0 * s * one**2 / h
    d2 = (-6.0 * one**2 + 24.0 * s * s * one) / h**2
    w = np.full(n, dt)
    w[0] = w[-1] = 0.5 * dt
    return phi, d1, d2, w


def window_length(r: SlipRecord, window_s: float) -> int:
    """Samples per weak-form window of ``window_s`` seconds (odd, at least
    :data:`MIN_WINDOW`)."""
    return window_samples(window_s, sample_interval(r.t), least=MIN_WINDOW)


def window_spans(r: SlipRecord, disc: str, m: int, stride: int | None = None
                 ) -> tuple[IntArray, IntArray, FloatArray]:
    """``(phase, start, direction)`` of every weak-form window ``[start, start + m)`` of a run:
    inside the slip phases of ``disc`` (numbered ``phase`` from 0), clear of their ends,
    without a velocity reversal; ``stride`` samples apart (default ``m // 2``)."""
    _, omega, rest = _disc(r, disc)
    phases, starts = [], []
    for phase, (i0, i1) in enumerate(intervals(~rest)):
        # Keep clear of the stick boundaries, where the velocity estimate is poorest.
        a = np.arange(i0 + 2, i1 - 2 - m + 1, stride or m // 2, dtype=np.int64)
        phases.append(np.full(a.size, phase, dtype=np.int64))
        starts.append(a)
    if not starts or omega.size < m:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    phase, start = np.concatenate(phases), np.concatenate(starts)
    om = sliding_window_view(omega, m)[start]
    direction = np.sign(om.sum(axis=1))
    reversal = (np.any(np.sign(om) == -direction[:, None], axis=1)
                & (np.abs(om).min(axis=1, initial=np.inf) > 0))
    keep = (direction != 0) & ~reversal
    return phase[keep], start[keep], direction[keep].astype(float)


def zoh_weights(phi: FloatArray, dt: float) -> FloatArray:
    """Quadrature weights of ``int u phi dt`` for a voltage held over each sample interval
    (a DAC): ``u_k int_{t_k}^{t_k+1} phi``. Trapezoidal weights would read a voltage step as a
    ramp over one interval, a systematic error at every step."""
    w = np.zeros_like(phi)
    w[:-1] = 0.5 * dt * (phi[:-1] + phi[1:])
    return w


@dataclass(frozen=True, slots=True)
class RunWindows:
    """The weak-form integrals of one run's windows of one disc (one entry per window, in the
    order of :func:`window_spans`).

    Angles enter centred on the window's middle sample (the discrete sums of ``phi'``,
    ``phi''`` are not exactly 0, and the angles grow to hundreds of radians).

    Attributes
    ----------
    m : int
        Samples per window.
    start, phase : int arrays
        First sample of each window, and the slip phase it lies in (numbered from 0).
    direction : float array
        Sign of the disc's velocity over the window.
    t_mid : float array
        Time of the window's middle sample [s].
    I0, I1, I2 : float arrays
        ``int phi`` [s], ``int theta phi'`` [rad], ``int theta phi''`` [rad/s].
    Ialpha, Ialpha1 : float arrays
        ``int alpha phi`` [rad s], ``int alpha phi'`` [rad].
    Iu, Iu1 : float arrays
        ``int u phi`` [V s] (zero-order hold), ``int u phi'`` [V] (``u`` held over each
        interval: the sum of ``u_k (phi_k+1 - phi_k)``).
    weights : float array
        ``phi`` times the quadrature weight at the samples of a window [s] (the same for
        every window of the run): ``sum(weights * x[a:a + m])`` is ``int x phi``.
    """

    m: int
    start: IntArray
    phase: IntArray
    direction: FloatArray
    t_mid: FloatArray
    I0: FloatArray
    I1: FloatArray
    I2: FloatArray
    Ialpha: FloatArray
    Ialpha1: FloatArray
    Iu: FloatArray
    Iu1: FloatArray
    weights: FloatArray

    def __len__(self) -> int:
        return len(self.start)


def run_windows(r: SlipRecord, disc: str, m: int, stride: int | None = None) -> RunWindows:
    """The weak-form integrals of every window of ``m`` samples of one run and disc
    (:func:`window_spans`, ``stride`` as there)."""
    dt = sample_interval(r.t)
    theta, _, _ = _disc(r, disc)
    phi, d1, d2, w = phi_and_derivatives(m, dt)
    w_u = zoh_weights(phi, dt)
    dphi = np.append(np.diff(phi), 0.0)
    alpha = r.alpha
    phase, start, direction = window_spans(r, disc, m, stride)
    mid = start + m // 2
    # Every window's samples at once (views, rows in the order of the windows); the products
    # and sums are those of one window at a time, element by element.
    th = sliding_window_view(theta, m)[start] - theta[mid][:, None]
    al = sliding_window_view(alpha, m)[start]
    u = sliding_window_view(r.u, m)[start]
    arrays = {
        "start": start, "phase": phase, "direction": direction, "t_mid": r.t[mid],
        "I0": np.full(start.size, np.sum(w * phi)),
        "I2": (w * th * d2).sum(axis=1), "I1": (w * th * d1).sum(axis=1),
        "Ialpha": (w * al * phi).sum(axis=1),
        "Ialpha1": (w * (al - alpha[mid][:, None]) * d1).sum(axis=1),
        "Iu": (w_u * u).sum(axis=1), "Iu1": (dphi * u).sum(axis=1),
    }
    return RunWindows(m=m, weights=w * phi, **arrays)
