"""The plausibility checks of a log's samples (``docs/data-format.md``, "Checks"): length,
times (increasing, duration, gaps), the amplifier's range, angles (jumps, wrapping, degrees by
speed and by encoder quantum), and, for a steady_state run, agreement with its row of
``runs.csv`` (final voltage, spin-up, direction of rotation); :func:`check_arrays`."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from scipy.ndimage import median_filter

from ..signals import encoder_quantum, increments
from .manifest import ManifestRow
from .messages import MAX_LISTED, Collector, g6, rows_text
from .settings import LoaderSettings
from .vocabulary import MANIFEST_FILE

FloatArray = npt.NDArray[np.float64]

__all__ = ["angle_problems", "check_arrays"]

_TWO_PI = 2.0 * math.pi
#: Largest deviation of an increment from a whole number of quanta, in quanta (degree check).
_QUANTUM_TOLERANCE = 5e-4
#: Samples in the running median of u used to recognise a spin-up (odd).
_SPIN_UP_MEDIAN = 11


def _at(t: FloatArray, k: int) -> str:
    """Location of sample k (0-based): 1-based data row and its t value."""
    return f"row {k + 1} (t={g6(t[k])} s)"


def check_arrays(
    a: Mapping[str, FloatArray],
    shown: str,
    row: ManifestRow | None,
    s: LoaderSettings,
    out: Collector,
) -> None:
    """All content checks of one log; ``row`` (its runs.csv row) enables the manifest checks."""
    t, u = a["t"], a["u"]
    n = t.size
    if n < s.min_samples:
        out.add(
            shown, None, f"has only {n} samples; expected at least min_samples = {s.min_samples}"
        )
    dt = np.diff(t)
    increasing = True
    if n >= 2:
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            increasing = False
            rows = [int(k) + 2 for k in bad]
            labels = [f"t={g6(t[k + 1])} after {g6(t[k])}" for k in bad[:MAX_LISTED]]
            out.add(
                shown,
                "column 't'",
                f"not strictly increasing at {rows_text(rows, labels)}; "
                "expected strictly increasing times in s (write t with enough digits)",
            )
    if increasing and n >= 2:
        duration = float(t[-1] - t[0])
        if duration < s.min_duration_s:
            out.add(
                shown,
                None,
                f"lasts only {g6(duration)} s (t = {g6(t[0])} .. {g6(t[-1])}); "
                f"expected at least min_duration_s = {g6(s.min_duration_s)} s",
            )
        median = float(np.median(dt))
        gaps = np.flatnonzero(dt > s.gap_factor * median)
        if gaps.size:
            rows = [int(k) + 2 for k in gaps]
            labels = [f"{g6(dt[k])} s after t={g6(t[k])}" for k in gaps[:MAX_LISTED]]
            out.add(
                shown,
                "column 't'",
                f"{gaps.size} gap{'s' if gaps.size > 1 else ''} in the "
                f"sampling at {rows_text(rows, labels)}; the median interval is {g6(median)} "
                f"s and intervals longer than gap_factor = {g6(s.gap_factor)} times it are "
                "gaps; expected a log without lost samples (split it into runs)",
            )
    u_lo, u_hi = s.u_range
    outside = np.flatnonzero((u < u_lo) | (u > u_hi))
    if outside.size:
        out.add(
            shown,
            "column 'u'",
            f"{outside.size} sample{'s' if outside.size > 1 else ''} "
            f"outside the amplifier's range u_range = [{g6(u_lo)}, {g6(u_hi)}] V, first at "
            f"{_at(t, int(outside[0]))} (u = {g6(u[outside[0]])} V); observed u in "
            f"[{g6(u.min())}, {g6(u.max())}] V",
        )
    if increasing and n >= 2:
        for name in ("theta_u", "theta_l"):
            for where, what in angle_problems(name, t, a[name], dt, s):
                out.add(shown, where, what)
    if row is not None and row.valid and row.purpose == "steady_state" and increasing and n >= 2:
        _check_manifest_agreement(t, u, shown, row, s, out)
        _check_direction(a, shown, row, out)


def _check_direction(
    a: Mapping[str, FloatArray], shown: str, row: ManifestRow, out: Collector
) -> None:
    """At a constant u_c, both discs end up turning in the direction of u_c (k_m > 0, eq. 1).

    A net rotation of more than one turn against ``sign(u_c)`` means an encoder counting the
    other way (or a sign flip of u). One turn of slack leaves room for the string's wind-up
    (``T_sl / k_theta`` = 3.6 rad in Table 1) and for transients.
    """
    if row.u_c is None or row.u_c == 0:
        return
    sign = 1.0 if row.u_c > 0 else -1.0
    for name in ("theta_u", "theta_l"):
        net = float(a[name][-1] - a[name][0])
        if sign * net < -_TWO_PI:
            out.add(
                shown,
                f"column {name!r}",
                f"{name} turns by {g6(net, signed=True)} rad over the run, against the sign "
                f"of u_c = {g6(row.u_c)} V; expected a positive u to turn both discs in the "
                "positive direction (flip the sign of this encoder's angle)",
            )


def _check_manifest_agreement(
    t: FloatArray, u: FloatArray, shown: str, row: ManifestRow, s: LoaderSettings, out: Collector
) -> None:
    assert row.u_c is not None
    u_c, tol = row.u_c, s.u_c_tolerance
    t_tail = t[-1] - s.final_fraction * (t[-1] - t[0])
    tail = t >= t_tail
    u_final = float(np.median(u[tail]))
    pct = f"{100 * s.final_fraction:g} %"
    if abs(u_final - u_c) > tol:
        out.add(
            shown,
            f"last {pct} (t >= {g6(t_tail)} s)",
            f"final voltage (median of u) is "
            f"{g6(u_final)} V but {MANIFEST_FILE} row {row.row} gives u_c = {g6(u_c)} V; "
            f"expected agreement within u_c_tolerance = {g6(tol)} V",
        )
        return
    # A running median over _SPIN_UP_MEDIAN samples keeps noise on a measured u from passing
    # for a spin-up; a real spin-up lasts seconds, i.e. thousands of samples.
    smooth = median_filter(u, size=min(_SPIN_UP_MEDIAN, u.size), mode="nearest")
    sign = 1.0 if u_c >= 0 else -1.0
    above = (sign * smooth > abs(u_c) + tol) if u_c != 0 else (np.abs(smooth) > tol)
    above_idx = np.flatnonzero(above)
    if row.start == "spun_up" and above_idx.size == 0:
        out.add(
            shown,
            "column 'u'",
            f"{MANIFEST_FILE} row {row.row} says start = spun_up but u "
            f"never exceeds |u_c| = {g6(abs(u_c))} V (+ {g6(tol)} V); expected the log to "
            "hold its own spin-up (a high voltage, then the step to u_c), or start = rest",
        )
    elif row.start == "rest" and above_idx.size:
        k0, k1 = int(above_idx[0]), int(above_idx[-1])
        out.add(
            shown,
            "column 'u'",
            f"{MANIFEST_FILE} row {row.row} says start = rest but u "
            f"exceeds |u_c| = {g6(abs(u_c))} V in {above_idx.size} samples (t = {g6(t[k0])} "
            f".. {g6(t[k1])} s, up to {g6(float(np.max(np.abs(u))))} V), which looks like a "
            "spin-up; expected start = spun_up for such a run",
        )


#: Jumps beyond this [rad] are no wrapped angle (thousands of turns in one sample).
_JUMP_HINT_MAX = 1e4


def _jump_hint(d: float) -> str:
    if not abs(d) < _JUMP_HINT_MAX:  # also inf and nan
        return " (far beyond any wrap: a corrupt value, an encoder glitch or a counter reset?)"
    k = round(d / _TWO_PI)
    if k != 0 and abs(d - k * _TWO_PI) < 1.0:
        return f" (close to {k:+d} x 2 pi: the angle looks wrapped)"
    k360 = round(d / 360.0)
    if k360 != 0 and abs(d - 360.0 * k360) < 18.0:
        return f" (close to {k360:+d} x 360: the angle looks like degrees wrapped at 360)"
    return " (a discontinuity: encoder glitch or counter reset?)"


def angle_problems(
    name: str, t: FloatArray, theta: FloatArray, dt: FloatArray, s: LoaderSettings
) -> list[tuple[str, str]]:
    """Wrapped angles and angles in degrees; see docs/data-format.md, "Checks".

    Rules, in this order, at most one problem per angle:

    1. *Jumps.* A change between consecutive samples larger than
       ``max(pi, omega_max_plausible * dt)``: no legitimate continuous angle moves half a turn
       in one sample unless the sampling is slower than ``omega_max / pi`` (32 Hz by default).
    2. *Confined wrapping* (slow sampling): values inside ``[0, 2 pi]`` or ``[-pi, pi]`` that
       change by more than pi between samples.
    3. *Speed.* The speed over ``speed_window_s`` exceeds ``omega_max_plausible`` anywhere.
    4. *Degree quantum* (``check_degree_quantum``): the increments are whole multiples of a
       quantum ``q`` with ``360/q`` a whole number of counts per revolution while ``2 pi/q``
       is not.
    """
    d = np.diff(theta)
    expected = "expected continuous (unwrapped) angles in rad, as counted by an incremental encoder"
    limit = np.maximum(math.pi, s.omega_max_plausible * dt)
    jumps = np.flatnonzero(np.abs(d) > limit)
    if jumps.size:
        k = int(jumps[0])
        more = f"; {jumps.size} such jumps in all" if jumps.size > 1 else ""
        return [
            (
                _at(t, k + 1),
                f"{name} jumps by {g6(d[k], signed=True)} rad from the previous sample"
                f"{_jump_hint(float(d[k]))}{more}; {expected}",
            )
        ]
    lo, hi = float(theta.min()), float(theta.max())
    eps = 1e-9 * max(1.0, abs(lo), abs(hi))
    confined = (lo >= -eps and hi <= _TWO_PI + eps) or (
        lo >= -math.pi - eps and hi <= math.pi + eps
    )
    big = np.flatnonzero(np.abs(d) > math.pi)
    if confined and big.size:
        k = int(big[0])
        return [
            (
                _at(t, k + 1),
                f"{name} stays within [{g6(lo)}, {g6(hi)}] rad and jumps by "
                f"{g6(d[k], signed=True)} rad from the previous sample ({big.size} such "
                f"jumps): it looks wrapped to one turn; {expected}",
            )
        ]

    quantum = _degree_quantum(theta) if s.check_degree_quantum else None
    degree_hint = (
        f"; its increments are multiples of {g6(quantum[0])} = 360/{quantum[1]}, the step of a "
        f"{quantum[1]} counts/rev encoder in degrees"
        if quantum
        else ""
    )
    n = t.size
    i = np.arange(n - 1)
    j = np.maximum(np.searchsorted(t, t[:-1] + s.speed_window_s, side="left"), i + 1)
    keep = j < n
    if not np.any(keep):
        i, j = np.array([0]), np.array([n - 1])
    else:
        i, j = i[keep], j[keep]
    speed = np.abs(theta[j] - theta[i]) / (t[j] - t[i])
    top = int(np.argmax(speed))
    if speed[top] > s.omega_max_plausible:
        v = float(speed[top])
        return [
            (
                _at(t, int(i[top])),
                f"{name} implies a speed of {g6(v)} rad/s (over "
                f"{g6(float(t[j[top]] - t[i[top]]))} s), beyond omega_max_plausible = "
                f"{g6(s.omega_max_plausible)} rad/s; if the angles are in degrees that is "
                f"{g6(math.radians(v))} rad/s: convert them with numpy.deg2rad"
                f"{degree_hint}; expected angles in rad",
            )
        ]
    if quantum:
        q, n_deg, n_rad = quantum
        return [
            (
                f"column {name!r}",
                f"{name} looks like degrees: its increments are multiples "
                f"of {g6(q)} = 360/{n_deg}, the step of a {n_deg} counts/rev encoder in degrees "
                f"(in rad it would be 2 pi/{g6(n_rad)}, not a whole number of counts); convert "
                "with numpy.deg2rad, or set check_degree_quantum: false if the encoder really "
                f"has {g6(n_rad)} counts per revolution in rad; expected angles in rad",
            )
        ]
    return []


def _degree_quantum(theta: FloatArray) -> tuple[float, int, float] | None:
    """``(q, 360/q, 2 pi/q)`` when ``theta`` is cleanly quantised with a degree-like quantum.

    The quantum ``q`` is the smallest non-zero increment (above float-formatting noise),
    refined by least squares over all increments (:func:`stickslip.signals.encoder_quantum`);
    the rule needs every increment to be a whole multiple of it within ``_QUANTUM_TOLERANCE``
    (else the signal is not recognisably encoder counts, e.g. written with too few digits, and
    the rule stays silent), and at least 10 of them. The tight tolerance also keeps a signal
    that never moves by less than m counts per sample from passing m counts off as the quantum
    unless m > 1/_QUANTUM_TOLERANCE, i.e. more than half a turn per sample (already rejected as
    a jump) for encoders up to 4000 counts/rev. Then ``360/q`` to be a whole number N >= 4 and
    ``2 pi/q`` not to be one, both judged with a tolerance that grows with the uncertainty of
    ``q``.
    """
    nz = increments(theta)
    if nz.size < 10:
        return None
    found = encoder_quantum(nz, tolerance=_QUANTUM_TOLERANCE, share=1.0, max_divisor=1,
                            refine=math.inf)
    if found is None:
        return None
    q = found
    counts = np.rint(nz / float(nz.min()))
    residual = nz - counts * q
    rel = float(np.sqrt(np.sum(residual**2))) / float(counts.sum()) / q + 1e-12
    n_deg, n_rad = 360.0 / q, _TWO_PI / q
    tol_deg, tol_rad = max(1e-3, 4 * n_deg * rel), max(1e-3, 4 * n_rad * rel)
    if tol_deg > 0.1 or n_deg < 4 or n_deg > 1e6:
        return None
    if abs(n_deg - round(n_deg)) <= tol_deg and abs(n_rad - round(n_rad)) > tol_rad:
        return q, int(round(n_deg)), n_rad
    return None
