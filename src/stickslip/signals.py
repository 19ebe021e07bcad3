"""What the stages read from a logged signal, one implementation each: the encoder quantum,
quantisation, the rest mask, stretches of True, the velocity estimate.

Identification (:mod:`stickslip.identify`), the experiment (:mod:`stickslip.experiment`), the
diagnosis (:mod:`stickslip.discrepancy`), the loader's checks (:mod:`stickslip.logs`) and the
virtual set-up (:mod:`stickslip.rig`) use these functions. Where the stages want different
tolerances or edge behaviour, that is a documented parameter, each caller passing its own
(say why where it is passed):

=============================  ===============================================================
concept                        function
=============================  ===============================================================
angle increments               :func:`increments` (the non-zero ones, pooled over runs)
encoder quantum                :func:`encoder_quantum` (a step of which the increments are
                               whole multiples), :func:`angle_step` (the step of any reading,
                               quantised or not: :func:`equivalent_quantum`)
quantisation                   :func:`quantise` (an encoder's or a DAC's reading),
                               :func:`counts` (a reading in whole counts)
rest                           :func:`rest_mask` (covered by a window within one count)
stretches of True              :func:`intervals`
velocity                       :func:`velocity` (cubic Savitzky-Golay inside each stretch of
                               motion, 0 at rest), :func:`window_samples`,
                               :func:`velocity_resolution`
=============================  ===============================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.ndimage import maximum_filter1d, minimum_filter1d
from scipy.signal import savgol_coeffs, savgol_filter

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "angle_step",
    "counts",
    "encoder_quantum",
    "equivalent_quantum",
    "increments",
    "intervals",
    "quantise",
    "rest_mask",
    "sample_interval",
    "velocity",
    "velocity_resolution",
    "window_samples",
]

#: Increments below this fraction of the largest absolute angle (at least 1 rad) are float
#: formatting noise, not moves: an encoder's step is many orders of magnitude larger.
MOVE_FLOOR = 1e-9
#: Fewest moves with which :func:`angle_step` checks a step (fewer: the smallest bounds it).
MIN_MOVES = 10


def _pieces(theta: npt.ArrayLike | Sequence[npt.ArrayLike]) -> list[FloatArray]:
    """One array, or the arrays of a sequence (the runs of one condition)."""
    if np.ndim(theta[0]) == 0:
        return [np.asarray(theta, dtype=float)]
    return [np.asarray(x, dtype=float) for x in theta]


def sample_interval(t: npt.ArrayLike) -> float:
    """The median sample interval [s] of the sample times ``t`` [s]."""
    return float(np.median(np.diff(t)))


def increments(theta: npt.ArrayLike | Sequence[npt.ArrayLike]) -> FloatArray:
    """The absolute angle increments between consecutive samples that are moves [rad]: above
    :data:`MOVE_FLOOR` times the largest absolute angle (at least 1 rad). A sequence of arrays
    (the runs of one condition, read by the same encoder) pools their increments; an increment
    never spans two arrays."""
    pieces = _pieces(theta)
    every = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
    scale = max(float(np.max(np.abs(every))) if every.size else 0.0, 1.0)
    d = np.abs(np.concatenate([np.diff(x) for x in pieces]))
    return d[d > MOVE_FLOOR * scale]


def encoder_quantum(moves: FloatArray, *, tolerance: float = 0.1, share: float = 0.99,
                    max_divisor: int = 8, refine: float | None = 3.0) -> float | None:
    """The encoder's step [rad]: the largest ``q`` of which (nearly) every move is a whole
    multiple, or None when no candidate fits (the signal is not recognisably encoder counts).

    The candidates are ``q0 / k``, ``k = 1 .. max_divisor``, ``q0`` the smallest move, largest
    first (so that a disc that never moves by a single count per sample is still read right).
    Each is refined by least squares over the moves of at most ``refine * k`` candidate steps
    (small multiples, whose count cannot be mistaken; ``math.inf``: all moves; None: the
    candidate as is), and accepted when at least ``share`` of all moves lie within
    ``tolerance`` steps of a whole multiple of the refined step.

    Parameters
    ----------
    moves : array
        The non-zero angle increments [rad] (:func:`increments`); at least one.
    tolerance : float
        Largest distance of a move from a whole multiple of the step [steps]. Default 0.1
        (the experiment: data written with few digits still pass).
    share : float
        Smallest share of the moves that must pass [-]. Default 0.99.
    max_divisor : int
        Largest ``k`` tried. Default 8; 1 tries the smallest move only.
    refine : float or None
        See above. Default 3.
    """
    q0 = float(np.min(moves))
    for k in range(1, max_divisor + 1):
        q = q0 / k
        if refine is not None:
            multiples = np.rint(moves / q)
            small = multiples <= refine * k
            q = float(moves[small].sum() / multiples[small].sum())
        ratio = moves / q
        if np.mean(np.abs(ratio - np.rint(ratio)) <= tolerance) >= share:
            return q
    return None


def equivalent_quantum(theta: npt.ArrayLike | Sequence[npt.ArrayLike]) -> float:
    """The step [rad] of the quantiser whose error has the noise of a continuous reading:
    ``sqrt(12) sigma``, ``sigma`` the robust standard deviation of the second differences
    divided by ``sqrt(6)`` (white noise of variance ``sigma^2`` gives second differences of
    variance ``6 sigma^2``); at least ``1e-12`` of the largest absolute angle (1 rad)."""
    pieces = _pieces(theta)
    every = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
    scale = max(float(np.max(np.abs(every))) if every.size else 0.0, 1.0)
    if every.size < 3:
        return 1e-12 * scale
    d2 = np.concatenate([x[2:] - 2.0 * x[1:-1] + x[:-2] for x in pieces if x.size >= 3])
    sigma = 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / math.sqrt(6.0)
    return max(math.sqrt(12.0) * sigma, 1e-12 * scale)


def angle_step(theta: npt.ArrayLike | Sequence[npt.ArrayLike]) -> tuple[float, bool]:
    """The angle step of a reading [rad] and whether the reading is quantised.

    :func:`encoder_quantum` with its defaults (moves within 0.1 step of a whole multiple, 99 %
    of them); with fewer than :data:`MIN_MOVES` moves the smallest bounds the step (too few to
    check). A reading that is not quantised (continuous and noisy) gets the step of the
    quantiser with the same noise (:func:`equivalent_quantum`) and ``False``. A sequence of
    arrays (the runs of one condition) pools their increments.
    """
    moves = increments(theta)
    if 0 < moves.size < MIN_MOVES:
        return float(moves.min()), True
    if moves.size >= MIN_MOVES:
        q = encoder_quantum(moves)
        if q is not None:
            return q, True
    return equivalent_quantum(theta), False


def quantise(x: npt.ArrayLike, step: float, phase: float | None = None) -> FloatArray:
    """The reading of an ideal quantiser of ``step``: ``step * round(x / step)``, the nearest
    level (a DAC), or, given ``phase`` [steps], ``step * floor(x / step + phase)`` (an
    incremental encoder, which reads the count of edges passed; ``phase`` the sub-count offset
    of its first edge)."""
    x = np.asarray(x, dtype=float)
    if phase is None:
        return np.round(x / step) * step
    return step * np.floor(x / step + phase)


def counts(theta: npt.ArrayLike, step: float) -> FloatArray:
    """A reading in whole encoder counts of ``step`` [rad] from its first sample (rounded:
    float noise and a sub-count offset vanish)."""
    theta = np.asarray(theta, dtype=float)
    return np.round((theta - theta[0]) / step)


def intervals(mask: npt.ArrayLike) -> list[tuple[int, int]]:
    """The stretches of True in ``mask``: ``[i0, i1)`` index pairs, in order."""
    d = np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def rest_mask(reading: npt.ArrayLike, window: int, span: float, *,
              partial_windows: bool = True) -> BoolArray:
    """Samples at rest: covered by a window of ``window`` consecutive samples over which the
    reading's range is at most ``span`` (the union of such windows, so that a stick phase
    covers the whole plateau of the reading).

    Parameters
    ----------
    reading : array
        An angle [rad], or a reading in counts (:func:`counts`).
    window : int
        Samples per window (odd or even).
    span : float
        Largest range of the reading over a window at rest, in its unit (e.g. 1.5 steps: a
        one-count dither is still rest).
    partial_windows : bool
        Whether windows cut short by the ends of the record count (the experiment: a stick
        phase at the end of a record is rest; default), or only whole windows
        (identification: a stick needs ``window`` samples in the record). A record shorter
        than the window holds one partial window, or none.
    """
    x = np.asarray(reading, dtype=float)
    n = x.size
    if n == 0 or (not partial_windows and window > n):
        return np.zeros(n, bool)
    m = max(1, min(int(window), n))
    # The window of sample i starts at i - m // 2; near the ends the filters cut it short.
    rng = maximum_filter1d(x, m, mode="nearest") - minimum_filter1d(x, m, mode="nearest")
    quiet = rng <= span
    if not partial_windows:
        quiet[: m // 2] = False
        quiet[n - m + m // 2 + 1:] = False
    # Sample j is covered by the window of sample i when i - m//2 <= j <= i - m//2 + m - 1:
    # the mirror image of that window (one sample to the right for an even m).
    return maximum_filter1d(quiet.astype(np.int8), m, mode="nearest",
                            origin=-(1 - m % 2)).astype(bool)


def window_samples(window_s: float, dt: float, least: int = 5) -> int:
    """An odd number of samples, at least ``least`` (odd), spanning about ``window_s`` [s] at
    the sample interval ``dt`` [s]."""
    return max(least, int(round(window_s / dt)) | 1)


def velocity_resolution(angle_step: float, window: int, dt: float) -> float:
    """Largest error [rad/s] that angle errors of at most ``angle_step / 2`` per sample cause in
    the cubic Savitzky-Golay derivative over ``window`` samples (:func:`velocity`):
    ``(q/2) sum |c_i|``, ``c_i`` the fit's derivative weights (about ``3.9 q / W``)."""
    weights = savgol_coeffs(window, 3, deriv=1, delta=dt)
    return 0.5 * angle_step * float(np.abs(weights).sum())


def velocity(theta: npt.ArrayLike, dt: float, window: int, rest: npt.ArrayLike | None = None, *,
             times: npt.ArrayLike | None = None, lone: str = "neighbours") -> FloatArray:
    """Angular velocity [rad/s] of an angle [rad] sampled every ``dt`` [s].

    The derivative of a cubic Savitzky-Golay fit over ``window`` samples (odd), fitted within
    each stretch where ``rest`` is False (never across a stick boundary, where it would
    overshoot), exactly 0 where ``rest`` is True. A stretch shorter than the window gets the
    longest odd fit it holds; one of 2-4 samples, finite differences.

    Parameters
    ----------
    times : array, optional
        The sample times [s]: the finite differences of short stretches use them (a log's own,
        possibly uneven times: identification) instead of the uniform ``dt`` (default: the
        experiment, which resamples onto a uniform grid first).
    lone : {"neighbours", "zero"}
        The velocity of a single moving sample between rest: the angle difference across its
        neighbours (default), or 0 (identification: no estimate inside the stretch).
    """
    theta = np.asarray(theta, dtype=float)
    rest = np.zeros(theta.size, bool) if rest is None else np.asarray(rest, bool)
    t = None if times is None else np.asarray(times, dtype=float)
    omega = np.zeros(theta.size)
    for a, b in intervals(~rest):
        n = b - a
        seg = theta[a:b]
        if n >= 5:
            m = min(window, n if n % 2 else n - 1)
            omega[a:b] = savgol_filter(seg, m, min(3, m - 2), deriv=1, delta=dt, mode="interp")
        elif n >= 2:
            omega[a:b] = np.gradient(seg, dt if t is None else t[a:b])
        elif lone == "neighbours":
            lo, hi = max(a - 1, 0), min(b, theta.size - 1)
            omega[a:b] = (theta[hi] - theta[lo]) / (max(hi - lo, 1) * dt)
    return omega
