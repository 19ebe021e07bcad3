"""The sensing resolution of a run (:class:`Resolution`) and the cycles of ``omega_l``
(:func:`find_cycles`; :mod:`stickslip.experiment`, steps 2 and 5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.signal import find_peaks

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Resolution:
    """The sensing resolution of one run, measured from the run.

    Attributes
    ----------
    angle_step, angle_step_upper : float
        Encoder step ``q`` of the lower and the upper disc [rad] (of the equivalent quantiser
        when the angle is not quantised).
    quantised : bool
        Whether the lower-disc angle is recognisably encoder counts.
    sample_interval : float
        Median sample interval ``dt`` [s].
    velocity_window, rest_window : float
        The windows actually used [s] (odd numbers of samples).
    velocity : float
        Velocity resolution ``dw`` [rad/s] (largest quantisation error of the velocity estimate).
    amplitude : float
        Smallest peak-to-peak amplitude of a cycle [rad/s].
    """

    angle_step: float
    angle_step_upper: float
    quantised: bool
    sample_interval: float
    velocity_window: float
    rest_window: float
    velocity: float
    amplitude: float


@dataclass(frozen=True, slots=True)
class Cycle:
    """One cycle of ``omega_l`` between two rising half-way crossings (log times [s]).

    ``omega_*`` [rad/s] (of the mirrored signal when ``u_c < 0``); ``t_max``, ``t_min`` [s] the
    times of the extremes; ``stick_time`` [s] the time at rest in the cycle; ``start_resolution``,
    ``end_resolution`` [s] the time resolutions of the two crossings; ``settled`` whether the
    cycle belongs to the steady part.
    """

    start: float
    end: float
    omega_max: float
    omega_min: float
    t_max: float
    t_min: float
    stick_time: float
    omega_mean: float
    start_resolution: float
    end_resolution: float
    settled: bool = False

    @property
    def period(self) -> float:
        return self.end - self.start

    @property
    def period_resolution(self) -> float:
        return self.start_resolution + self.end_resolution


def parabolic_vertex(t: FloatArray, y: FloatArray, i: int) -> tuple[float, float]:
    """Time and value of the extremum of the parabola through samples ``i-1, i, i+1``."""
    if i <= 0 or i >= y.size - 1:
        return float(t[i]), float(y[i])
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    den = y0 - 2.0 * y1 + y2
    if den == 0.0:
        return float(t[i]), float(y1)
    s = float(np.clip(0.5 * (y0 - y2) / den, -1.0, 1.0))
    return float(t[i] + s * 0.5 * (t[i + 1] - t[i - 1])), float(y1 - 0.25 * (y0 - y2) * s)


def _crossing(t: FloatArray, omega: FloatArray, j: int, level: float, dw: float
              ) -> tuple[float, float]:
    """Time at which ``omega`` rises through ``level`` between samples ``j`` and ``j + 1``, and
    its time resolution ``dw / slope``."""
    rise = omega[j + 1] - omega[j]
    frac = (level - omega[j]) / rise
    slope = rise / (t[j + 1] - t[j])
    return float(t[j] + frac * (t[j + 1] - t[j])), float(dw / slope)


def find_cycles(t: FloatArray, omega: FloatArray, theta: FloatArray, rest: BoolArray,
                amplitude: float, dw: float) -> list[Cycle]:
    """The complete cycles of ``omega`` [rad/s] sampled at ``t`` [s] (procedure, step 5).

    ``amplitude`` [rad/s] is the smallest prominence of a peak, ``dw`` [rad/s] the velocity
    resolution (for the time resolution of the crossings).
    """
    peaks, _ = find_peaks(omega, prominence=amplitude)
    crossings: list[tuple[float, float, int]] = []  # time, its resolution, index after it
    previous = 0
    for p in peaks:
        trough = previous + int(np.argmin(omega[previous:p + 1]))
        level = 0.5 * (omega[trough] + omega[p])
        seg = omega[trough:p + 1]
        up = np.flatnonzero((seg[:-1] < level) & (seg[1:] >= level))
        if up.size:
            j = trough + int(up[-1])
            crossings.append((*_crossing(t, omega, j, level, dw), int(p)))
        previous = int(p)
    if peaks.size and crossings and crossings[-1][2] == peaks[-1]:
        # The record may end on the rising flank after the last trough, before the next peak
        # can be confirmed: that flank's half-way crossing still closes the last cycle.
        p = int(peaks[-1])
        trough = p + int(np.argmin(omega[p:]))
        level = 0.5 * (omega[trough] + omega[p])
        seg = omega[trough:]
        up = np.flatnonzero((seg[:-1] < level) & (seg[1:] >= level))
        if up.size:
            j = trough + int(up[0])
            crossings.append((*_crossing(t, omega, j, level, dw), j + 1))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    cycles = []
    for (c0, r0, p0), (c1, r1, p1) in zip(crossings[:-1], crossings[1:], strict=True):
        i0, i1 = np.searchsorted(t, [c0, c1])
        trough = p0 + int(np.argmin(omega[p0:p1 + 1]))
        t_max, w_max = parabolic_vertex(t, omega, p0)
        if rest[trough]:
            t_min, w_min = float(t[trough]), 0.0
        else:
            t_min, w_min = parabolic_vertex(t, omega, trough)
        travelled = float(np.interp(c1, t, theta) - np.interp(c0, t, theta))
        cycles.append(Cycle(start=c0, end=c1, omega_max=w_max, omega_min=w_min, t_max=t_max,
                            t_min=t_min, stick_time=float(rest[i0:i1].sum() * dt),
                            omega_mean=travelled / (c1 - c0), start_resolution=r0,
                            end_resolution=r1))
    return cycles
