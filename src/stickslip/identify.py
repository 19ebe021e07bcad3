"""Identification of the model's parameters from measured logs (the paper's §3 and §5.2).

Two stages, both by nonlinear least squares:

1. **Equation error in weak form.** The equations of motion (1) are multiplied by smooth test
   functions ``phi`` supported inside slip phases and integrated by parts twice, so that
   accelerations and velocities never have to be estimated from the quantised encoder angles::

       int J w' phi dt = J int theta phi'' dt,        int b w phi dt = -b int theta phi' dt

   (``phi = (1 - s^2)^3`` on windows of ``window_s``, so ``phi`` and ``phi'`` vanish at the ends).
   Upper disc, each window where it slips in direction ``s``::

       J_u I[theta_u phi''] - k_theta I[alpha phi] + (s T_su + dT_su) I[phi]
           - (b_u + s db_u) I[theta_u phi'] = k_m I[u phi]

   lower disc, each window where it slips::

       J_A I[theta_l phi''] + k_theta I[alpha phi] + s T_cl I[phi]
           + s (T_sl - T_cl) I[exp(-|w_l/omega_sl|^delta_sl) phi] - b_l I[theta_l phi'] = 0

   Everything but ``omega_sl, delta_sl`` enters linearly: separable least squares (variable
   projection), the linear part solved exactly for each ``(omega_sl, delta_sl)``. Only the
   Stribeck term needs a velocity, taken from a Savitzky-Golay fit of ``theta_l`` within the
   slip phase (never across a stick boundary). Windows never straddle a stick boundary.
   This was chosen over the classical route (Savitzky-Golay velocities and accelerations in the
   equations of motion) by a test on rig data with known truth
   (``tests/test_identify.py::test_weak_form_beats_differentiation``): differentiating
   quantised angles twice biases the inertias and the viscous terms.

2. **Output error by multiple shooting.** The model is simulated exactly (``stickslip.simulate``)
   over short segments that start from measured states: one segment per slip phase of the
   lower disc, started shortly before the measured break-away while the disc still sticks (so
   the simulated break-away, governed by ``T_sl``, is compared with the measured one), and
   windows of ``horizon_s`` in runs without stick. The residuals are the simulated minus the
   measured angles of both discs. Single shooting over whole stick-slip records would face a
   cost surface with a local minimum per cycle; segments keep it smooth.

Parameters that are physically the same in all conditions (``shared``: by default the upper
disc, the string and the inertias) are estimated jointly over all conditions; the lower-disc
friction per condition. Torques and inertias are identifiable only up to a common scale from
motion data: the scale comes from ``known`` (e.g. ``k_m`` from the motor's datasheet), whose
parameters are held fixed.

Uncertainty: the residuals are coloured (a segment's residuals are strongly correlated), so the
Jacobian covariance ``s^2 (J^T J)^-1`` understates the errors. It is checked with a block
bootstrap over segments (each replicate resamples whole segments, per condition, and takes one
Gauss-Newton step from the optimum on the resampled residuals and Jacobian rows); the larger of
the two standard errors is reported, with normal 95 % intervals. Parameters whose relative
standard error exceeds ``poorly_determined`` or whose correlation with another exceeds 0.95 are
flagged.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.ndimage import maximum_filter1d, minimum_filter1d
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from . import simulate as _sim
from .identifiability import RANK_TOLERANCE, held_value, holdable, null_directions, resolve
from .logs import Condition, Run
from .model import NOMINAL, UNITS, Parameters

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]

UPPER_NAMES = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u")
LOWER_NAMES = ("J_A", "T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")
FIT_NAMES = UPPER_NAMES + LOWER_NAMES
#: Parameters shared by all conditions by default (upper disc, string, inertias).
DEFAULT_SHARED = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u", "J_A")
_LINEAR = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u", "J_A", "T_cl", "dT_l", "b_l")
_NONLINEAR = ("omega_sl", "delta_sl")
_LOWER_BOUNDS = {"J_u": 1e-6, "k_theta": 1e-6, "T_su": 0.0, "dT_su": -np.inf, "b_u": 0.0,
                 "db_u": -np.inf, "J_A": 1e-6, "T_sl": 0.0, "T_cl": 0.0, "omega_sl": 1e-3,
                 "delta_sl": 0.3, "b_l": 0.0}
_UPPER_BOUNDS = {"delta_sl": 8.0}
#: Smallest Stribeck drop, relative to T_sl, whose shape the fit estimates: a smaller one
#: cannot produce the negative damping the Stribeck term stands for (a friction curve that
#: flat is Coulomb plus viscous; the fitted "shape" would describe the encoder's bias).
MIN_DROP = 0.01
#: Largest standard error of log omega_sl or log delta_sl (a factor e) with which the
#: equation-error fit still counts the Stribeck shape as determined.
MAX_LOG_SE = 1.0
#: Output-error residual RMS [encoder counts] above which the model is reported as not fitting
#: (ten times the 0.29 counts of quantisation noise alone).
MISFIT_COUNTS = 3.0


@dataclass(frozen=True, slots=True)
class IdentificationSettings:
    """Options of the identification (config block ``identification``).

    ``shared``: parameters estimated jointly across conditions; ``equation_error``: stage 1 in
    ``"weak_form"`` or, for comparison, with Savitzky-Golay ``"derivatives"``; ``window_s``
    [s]: width of the weak-form test functions; ``stick_min_s`` [s]: shortest rest recognised
    as a stick phase;
    ``velocity_window_s`` [s]: Savitzky-Golay window for velocities (Stribeck term and initial
    states only); ``pre_break_s`` [s]: how long before a measured break-away a segment starts
    (the measured break-away lags the true one: the disc must first move by a count);
    ``horizon_s`` [s]: segment length in slip-only stretches; ``max_segments_per_run``;
    ``decimate``: use every n-th sample in the output-error residuals; ``bootstrap``: number of
    replicates; ``bootstrap_block_s`` [s]: length of the stage-1 bootstrap blocks (about a
    cycle: residuals within a block are correlated, across blocks nearly not);
    ``output_error``: run stage 2; ``rtol``: simulator tolerance in stage 2;
    ``poorly_determined``: relative standard error above which a parameter is flagged;
    ``seed``: of the bootstrap; ``defaults``: values at which to hold parameters the data do not
    determine, overriding :data:`stickslip.identifiability.DEFAULTS` (e.g. a known asymmetry).
    """

    shared: tuple[str, ...] = DEFAULT_SHARED
    equation_error: str = "weak_form"
    window_s: float = 0.4
    stick_min_s: float = 0.1
    velocity_window_s: float = 0.2
    pre_break_s: float = 1.0
    horizon_s: float = 2.5
    max_segments_per_run: int = 6
    decimate: int = 4
    bootstrap: int = 400
    bootstrap_block_s: float = 5.0
    output_error: bool = True
    rtol: float = 1e-8
    poorly_determined: float = 0.1
    seed: int = 0
    defaults: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = set(self.shared) - set(FIT_NAMES)
        if unknown:
            raise ValueError(f"identification.shared: unknown parameter(s) {sorted(unknown)}; "
                             f"choose from {list(FIT_NAMES)}")
        object.__setattr__(self, "shared", tuple(self.shared))
        unknown = set(self.defaults) - set(FIT_NAMES)
        if unknown:
            raise ValueError(f"identification.defaults: unknown parameter(s) {sorted(unknown)}; "
                             f"choose from {list(FIT_NAMES)}")
        object.__setattr__(self, "defaults", {k: float(v) for k, v in self.defaults.items()})
        if self.equation_error not in ("weak_form", "derivatives"):
            raise ValueError("identification.equation_error must be 'weak_form' or "
                             f"'derivatives', got {self.equation_error!r}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, object] | None) -> IdentificationSettings:
        return cls(**dict(mapping or {}))


# ---------------------------------------------------------------------------------------------
# Preprocessing: quantum, stick phases, velocities
# ---------------------------------------------------------------------------------------------
def encoder_quantum(theta: FloatArray) -> float:
    """The encoder's resolution [rad]: the largest ``q`` of which (nearly) every angle increment
    is a whole multiple (so a disc that never moves by a single count is still read right)."""
    d = np.abs(np.diff(np.asarray(theta, float)))
    d = d[d > 1e-9]
    if d.size == 0:
        return 2 * np.pi / 1e4
    q0 = float(np.min(d))
    for k in range(1, 9):
        q = q0 / k
        frac = np.abs(d / q - np.round(d / q))
        if np.mean(frac < 0.02) > 0.99:
            return q
    return q0  # not a quantised signal: the smallest increment stands in


def stick_mask(t: FloatArray, theta: FloatArray, quantum: float, min_duration: float
               ) -> npt.NDArray[np.bool_]:
    """Samples at which the disc is at rest: over some window of ``min_duration`` containing
    the sample, the angle stays within one encoder count (so a count flickering at rest does not
    break a stick phase)."""
    dt = float(np.median(np.diff(t)))
    m = max(3, int(math.ceil(min_duration / dt)))
    k = np.round((theta - theta[0]) / quantum)
    spread = maximum_filter1d(k, m, origin=-(m // 2)) - minimum_filter1d(k, m, origin=-(m // 2))
    quiet = spread <= 1.0  # the window starting at each sample is quiet
    quiet[len(k) - m + 1:] = False
    # Every sample covered by a quiet window is at rest.
    covered = np.convolve(quiet.astype(float), np.ones(m))[: len(k)] > 0
    return covered


def _intervals(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``[i0, i1)`` index intervals where ``mask`` is True."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _velocity(t: FloatArray, theta: FloatArray, rest: npt.NDArray[np.bool_], window_s: float
              ) -> FloatArray:
    """Savitzky-Golay velocity within each slip phase (exactly 0 at rest)."""
    dt = float(np.median(np.diff(t)))
    omega = np.zeros_like(theta)
    w = max(5, int(round(window_s / dt)) | 1)
    for i0, i1 in _intervals(~rest):
        n = i1 - i0
        if n < 5:
            omega[i0:i1] = np.gradient(theta[i0:i1], t[i0:i1]) if n > 1 else 0.0
            continue
        wn = min(w, n if n % 2 else n - 1)
        omega[i0:i1] = savgol_filter(theta[i0:i1], wn, min(3, wn - 2), deriv=1, delta=dt)
    return omega


@dataclass(frozen=True, slots=True)
class Prepared:
    """One run, prepared: stick masks, velocities and the voltage as steps."""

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
        return self.theta_l - self.theta_u


def prepare_run(condition: str, run: Run, settings: IdentificationSettings) -> Prepared:
    t = np.asarray(run.t, float)
    q_u, q_l = encoder_quantum(run.theta_u), encoder_quantum(run.theta_l)
    rest_u = stick_mask(t, run.theta_u, q_u, settings.stick_min_s)
    rest_l = stick_mask(t, run.theta_l, q_l, settings.stick_min_s)
    change = np.flatnonzero(np.diff(run.u) != 0.0) + 1
    starts = np.concatenate([[0], change])
    return Prepared(
        condition, run.run, t, np.asarray(run.u, float), np.asarray(run.theta_u, float),
        np.asarray(run.theta_l, float),
        _velocity(t, run.theta_u, rest_u, settings.velocity_window_s),
        _velocity(t, run.theta_l, rest_l, settings.velocity_window_s), rest_u, rest_l, q_u,
        q_l, t[starts].copy(), np.asarray(run.u, float)[starts].copy(),
    )


# ---------------------------------------------------------------------------------------------
# Stage 1: weak-form equation error
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Windows:
    """Weak-form integrals of one disc's windows (one row per window)."""

    condition: npt.NDArray[np.int64]
    segment: npt.NDArray[np.int64]  # cluster id for the bootstrap
    direction: FloatArray
    I0: FloatArray  # int phi
    I2: FloatArray  # int theta phi''
    I1: FloatArray  # int theta phi'
    Ialpha: FloatArray
    Iu: FloatArray
    omega: FloatArray  # velocity samples of all windows, concatenated (Stribeck term)
    weights: FloatArray  # phi * quadrature weight at those samples
    starts: npt.NDArray[np.int64]  # where each window's samples begin in omega, weights
    t_mid: FloatArray
    run: list[str]

    @classmethod
    def from_columns(cls, cols: dict[str, list]) -> _Windows:
        arr = {k: np.asarray(v, dtype=np.int64 if k in ("condition", "segment") else float)
               for k, v in cols.items() if k not in ("omega", "weights", "run")}
        lengths = [len(o) for o in cols["omega"]]
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        flat = (np.concatenate(cols["omega"]) if lengths else np.zeros(0),
                np.concatenate(cols["weights"]) if lengths else np.zeros(0))
        return cls(**arr, omega=flat[0], weights=flat[1], starts=starts, run=cols["run"])

    def window_sums(self, values: FloatArray) -> FloatArray:
        """Per window: the sum of ``weights * values`` over its samples."""
        if self.starts.size == 0:
            return np.zeros(0)
        return np.add.reduceat(self.weights * values, self.starts)


_WINDOW_COLUMNS = ("condition", "segment", "direction", "I0", "I2", "I1", "Ialpha", "Iu",
                   "omega", "weights", "t_mid", "run")


def _phi(n: int, dt: float):
    s = np.linspace(-1.0, 1.0, n)
    h = 0.5 * (n - 1) * dt
    one = 1.0 - s * s
    phi = one**3
    d1 = -6.0 * s * one**2 / h
    d2 = (-6.0 * one**2 + 24.0 * s * s * one) / h**2
    w = np.full(n, dt)
    w[0] = w[-1] = 0.5 * dt
    return phi, d1, d2, w


def window_length(r: Prepared, window_s: float) -> int:
    """Samples per weak-form window of ``window_s`` seconds (odd, at least 9)."""
    return max(9, int(round(window_s / float(np.median(np.diff(r.t))))) | 1)


def window_spans(r: Prepared, disc: str, m: int, stride: int | None = None):
    """``(phase, a, direction)`` of every weak-form window ``[a, a + m)`` of a run: inside the
    slip phases of ``disc`` (numbered ``phase`` from 0), clear of their ends, without a
    velocity reversal; ``stride`` samples apart (default ``m // 2``)."""
    rest = r.rest_u if disc == "upper" else r.rest_l
    omega = r.omega_u if disc == "upper" else r.omega_l
    for phase, (i0, i1) in enumerate(_intervals(~rest)):
        # Keep clear of the stick boundaries, where the velocity estimate is poorest.
        for a in range(i0 + 2, i1 - 2 - m + 1, stride or m // 2):
            om = omega[a:a + m]
            direction = np.sign(np.sum(om))
            if direction == 0 or np.any(np.sign(om) == -direction) and np.abs(om).min() > 0:
                continue  # a reversal inside the window: skip
            yield phase, a, float(direction)


def zoh_weights(phi: FloatArray, dt: float) -> FloatArray:
    """Quadrature weights of ``int u phi dt`` for a voltage held over each sample interval
    (a DAC): ``u_k int_{t_k}^{t_k+1} phi``. Trapezoidal weights would read a voltage step as a
    ramp over one interval, a systematic error at every step."""
    w = np.zeros_like(phi)
    w[:-1] = 0.5 * dt * (phi[:-1] + phi[1:])
    return w


def _windows(runs: Sequence[Prepared], disc: str, cond_index: Mapping[str, int],
             settings: IdentificationSettings, segment_offset: int = 0) -> _Windows:
    cols: dict[str, list] = {k: [] for k in _WINDOW_COLUMNS}
    seg = segment_offset
    for r in runs:
        dt = float(np.median(np.diff(r.t)))
        m = window_length(r, settings.window_s)
        theta = r.theta_u if disc == "upper" else r.theta_l
        omega = r.omega_u if disc == "upper" else r.omega_l
        phi, d1, d2, w = _phi(m, dt)
        w_u = zoh_weights(phi, dt)
        alpha = r.alpha
        last = -1
        for phase, a, direction in window_spans(r, disc, m):
            if phase != last:
                seg, last = seg + 1, phase
            sl = slice(a, a + m)
            om = omega[sl]
            cols["condition"].append(cond_index[r.condition])
            cols["segment"].append(seg)
            cols["direction"].append(direction)
            cols["I0"].append(np.sum(w * phi))
            # Centred angles: the discrete sums of phi', phi'' are not exactly 0, and the
            # angles grow to hundreds of radians.
            th = theta[sl] - theta[a + m // 2]
            cols["I2"].append(np.sum(w * th * d2))
            cols["I1"].append(np.sum(w * th * d1))
            cols["Ialpha"].append(np.sum(w * alpha[sl] * phi))
            cols["Iu"].append(np.sum(w_u * r.u[sl]))
            cols["omega"].append(om.copy())
            cols["weights"].append(w * phi)
            cols["t_mid"].append(r.t[a + m // 2])
            cols["run"].append(r.run)
    return _Windows.from_columns(cols)


def _samples(runs: Sequence[Prepared], disc: str, cond_index: Mapping[str, int],
             settings: IdentificationSettings, segment_offset: int = 0) -> _Windows:
    """The classical alternative to the weak form: the equations of motion at each slip sample
    with Savitzky-Golay velocities and accelerations. Written as one-sample "windows" with
    ``I0 = 1, I2 = w', I1 = -w`` so that the same design matrix serves (kept for the test that
    chose the weak form, and for comparisons)."""
    cols: dict[str, list] = {k: [] for k in _WINDOW_COLUMNS}
    seg = segment_offset
    for r in runs:
        dt = float(np.median(np.diff(r.t)))
        w = max(7, int(round(settings.velocity_window_s / dt)) | 1)
        theta = r.theta_u if disc == "upper" else r.theta_l
        rest = r.rest_u if disc == "upper" else r.rest_l
        for i0, i1 in _intervals(~rest):
            seg += 1
            i0, i1 = i0 + 2, i1 - 2
            if i1 - i0 < w:
                continue
            sl = slice(i0, i1)
            om = savgol_filter(theta[sl], w, 3, deriv=1, delta=dt)
            acc = savgol_filter(theta[sl], w, 3, deriv=2, delta=dt)
            keep = np.abs(om) > 0
            n = int(keep.sum())
            cols["condition"] += [cond_index[r.condition]] * n
            cols["segment"] += [seg] * n
            cols["direction"] += list(np.sign(om[keep]))
            cols["I0"] += [1.0] * n
            cols["I2"] += list(acc[keep])
            cols["I1"] += list(-om[keep])
            cols["Ialpha"] += list(r.alpha[sl][keep])
            cols["Iu"] += list(r.u[sl][keep])
            cols["omega"] += [np.array([x]) for x in om[keep]]
            cols["weights"] += [np.ones(1)] * n
            cols["t_mid"] += list(r.t[sl][keep])
            cols["run"] += [r.run] * n
    return _Windows.from_columns(cols)


class _Layout:
    """Where each condition's parameters live in a joint parameter vector."""

    def __init__(self, names: Sequence[str], shared: Sequence[str], n_conditions: int):
        self.names = tuple(names)
        self.index: dict[tuple[str, int], int] = {}
        self.labels: list[tuple[str, str]] = []
        k = 0
        for name in self.names:
            if name in shared:
                for c in range(n_conditions):
                    self.index[(name, c)] = k
                self.labels.append((name, "shared"))
                k += 1
            else:
                for c in range(n_conditions):
                    self.index[(name, c)] = k
                    self.labels.append((name, str(c)))
                    k += 1
        self.size = k

    def column(self, name: str, cond: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        return np.array([self.index[(name, int(c))] for c in cond], dtype=np.int64)


def _stribeck_integrals(win: _Windows, omega_sl: FloatArray, delta_sl: FloatArray) -> FloatArray:
    """Per window: int exp(-|w_l/omega_sl|^delta_sl) phi dt, with its condition's values."""
    lengths = np.diff(np.append(win.starts, win.omega.size))
    cond = np.repeat(win.condition, lengths)
    return win.window_sums(np.exp(-(np.abs(win.omega / omega_sl[cond]) ** delta_sl[cond])))


def _design(up: _Windows, lo: _Windows, lin: _Layout, known: list[dict[str, float]],
            e_lower: FloatArray):
    """Linear system A x = y of the weak-form equations; ``known`` values move to ``y``."""
    n_up, n_lo = len(up.I0), len(lo.I0)
    A = np.zeros((n_up + n_lo, lin.size))
    y = np.zeros(n_up + n_lo)
    rows_up = np.arange(n_up)
    upper_terms = {"J_u": up.I2, "k_theta": -up.Ialpha, "T_su": up.direction * up.I0,
                   "dT_su": up.I0, "b_u": -up.I1, "db_u": -up.direction * up.I1}
    k_m = np.array([known[c]["k_m"] for c in up.condition]) if n_up else np.zeros(0)
    y[:n_up] = k_m * up.Iu
    rows_lo = n_up + np.arange(n_lo)
    lower_terms = {"J_A": lo.I2, "k_theta": lo.Ialpha, "T_cl": lo.direction * lo.I0,
                   "dT_l": lo.direction * e_lower, "b_l": -lo.I1}
    for terms, rows, cond in ((upper_terms, rows_up, up.condition),
                              (lower_terms, rows_lo, lo.condition)):
        for name, values in terms.items():
            for c in np.unique(cond):
                sel = cond == c
                if name in known[c]:  # a fixed parameter: its term goes to the right side
                    y[rows[sel]] -= known[c][name] * values[sel]
                else:
                    A[rows[sel], lin.index[(name, int(c))]] += values[sel]
    return A, y


@dataclass(frozen=True, slots=True)
class Undetermined:
    """A parameter the data do not determine (:mod:`stickslip.identifiability`): held at
    ``value`` (``held_at`` says where the value comes from), for ``reason``."""

    value: float
    held_at: str
    reason: str


@dataclass(frozen=True, slots=True)
class EquationErrorFit:
    """Result of stage 1 for all conditions.

    ``held``: per condition, the parameters the weak-form equations do not determine, held at
    a documented value in this stage and the next; ``unresolved``: per condition, directions
    the data do not determine that no holdable parameter removes (the condition cannot be
    identified; empty for a usable fit).
    """

    values: list[dict[str, float]]  # per condition, every FIT_NAME
    standard_errors: list[dict[str, float]]
    rms_upper: float
    rms_lower: float
    n_windows_upper: int
    n_windows_lower: int
    friction_samples: pd.DataFrame
    held: list[dict[str, Undetermined]] = field(default_factory=list)
    unresolved: list[list[str]] = field(default_factory=list)
    r2_upper: list[float] = field(default_factory=list)


def _label_text(conditions: Sequence[str]):
    def text(label) -> str:
        name, which = label
        return name if which == "shared" or len(conditions) == 1 else (
            f"{name}[{conditions[int(which)]}]")
    return text


def _asymmetry_reason(name: str, directions: FloatArray, shared: bool) -> str | None:
    """Why an upper-disc asymmetry is not determined, when the windows show it: the upper disc
    slips in one direction only, so the other direction's level enters no equation."""
    seen = set(np.unique(directions).tolist())
    if seen not in ({1.0}, {-1.0}):
        return None
    missing = "negative" if seen == {1.0} else "positive"
    level = "T_su - dT_su" if missing == "negative" else "T_su + dT_su"
    if name == "db_u":
        level = "b_u - db_u" if missing == "negative" else "b_u + db_u"
    where = " of the conditions sharing it" if shared else ""
    return (f"no slip of the upper disc in the {missing} direction in any run{where}: its "
            f"{missing} level {level} enters no equation, so the asymmetry {name} is not "
            "determined")


def fit_equation_error(prepared: Sequence[Prepared], conditions: Sequence[str],
                       known: Sequence[Mapping[str, float]], settings: IdentificationSettings,
                       *, bootstrap: int | None = None,
                       defaults: Mapping[str, float] | None = None,
                       upper_only: bool = False) -> EquationErrorFit:
    """Stage 1 (see module docstring) over all conditions jointly.

    Parameters the weak-form equations do not determine (:mod:`stickslip.identifiability`)
    are held: first the upper disc's (asymmetries without runs in both directions), then the
    Stribeck shape where the data show no Stribeck drop. ``defaults``: values to hold them at
    instead of :data:`stickslip.identifiability.DEFAULTS`. ``upper_only``: fit the upper
    disc's equation only (the lower disc's values are NaN), e.g. to screen a condition.
    """
    cond_index = {c: i for i, c in enumerate(conditions)}
    nc = len(conditions)
    known = [dict(k) for k in known]
    held: list[dict[str, Undetermined]] = [{} for _ in range(nc)]
    rows = {"weak_form": _windows, "derivatives": _samples}[settings.equation_error]
    up = rows(prepared, "upper", cond_index, settings)
    lo = (_Windows.from_columns({k: [] for k in _WINDOW_COLUMNS}) if upper_only
          else rows(prepared, "lower", cond_index, settings, segment_offset=10**6))
    if (len(lo.I0) == 0 and not upper_only) or len(up.I0) == 0:
        disc = "lower" if len(lo.I0) == 0 else "upper"
        raise ValueError(f"no slip phases of the {disc} disc long enough for the weak form: "
                         f"need windows of {settings.window_s} s")
    # The lower equation is homogeneous: its scale comes from k_theta, which the upper
    # equation ties to the known k_m. So the upper disc is solved first, then the lower disc
    # with the upper disc's values fixed.
    lin = _Layout(_LINEAR, [n for n in settings.shared if n in _LINEAR], nc)
    nl = _Layout(_NONLINEAR, [n for n in settings.shared if n in _NONLINEAR], nc)
    n_up = len(up.I0)
    label_text = _label_text(conditions)

    def fixed(c: int) -> dict[str, float]:
        return {**known[c], **{n: h.value for n, h in held[c].items()}}

    def upper_columns() -> list[int]:
        return sorted({lin.index[(n, c)] for n in UPPER_NAMES for c in range(nc)
                       if n not in fixed(c)})

    def hold(label, reason: str) -> None:
        name, which = label
        value, why = held_value(name, defaults)
        for c in (range(nc) if which == "shared" else [int(which)]):
            held[c][name] = Undetermined(value, why, reason)

    # Identifiability of the upper disc's equations: hold what they do not determine.
    unresolved: list[list[str]] = [[] for _ in range(nc)]
    upper_cols = upper_columns()
    A, y = _design(up, lo, lin, [fixed(c) for c in range(nc)], np.zeros(len(lo.I0)))
    labels = [lin.labels[k] for k in upper_cols]
    found = resolve(A[:n_up][:, upper_cols], labels, lambda lab: holdable(lab[0], defaults))
    for label, direction in found.held.items():
        name, which = label
        conds = list(range(nc)) if which == "shared" else [int(which)]
        reason = None
        if name in ("dT_su", "db_u"):
            reason = _asymmetry_reason(name, up.direction[np.isin(up.condition, conds)],
                                       which == "shared" and nc > 1)
        hold(label, reason or (
            f"the weak-form equations of the upper disc determine only the combination "
            f"{direction.text(label_text)} (singular value {direction.ratio:.1e} of the "
            f"largest, below the threshold {RANK_TOLERANCE:g})"))
    for direction in found.unresolved:
        text = (f"the data do not determine the combination {direction.text(label_text)} of "
                "the upper disc's parameters, and none of them has a value to hold")
        for _, which in direction.components:
            for c in (range(nc) if which == "shared" else [int(which)]):
                unresolved[c].append(text)
    upper_cols = upper_columns()
    A, y = _design(up, lo, lin, [fixed(c) for c in range(nc)], np.zeros(len(lo.I0)))
    x_up, *_ = np.linalg.lstsq(A[:n_up][:, upper_cols], y[:n_up], rcond=None)
    res_up = A[:n_up][:, upper_cols] @ x_up - y[:n_up]
    s_up = float(np.sqrt(np.mean(res_up**2))) if n_up else float("nan")
    r2_upper = []
    for c in range(nc):  # the share of the motor torque's variation the fit explains
        sel = up.condition == c
        spread = float(np.sum((y[:n_up][sel] - np.mean(y[:n_up][sel])) ** 2)) if sel.any() \
            else 0.0
        r2_upper.append(1.0 - float(np.sum(res_up[sel] ** 2)) / spread if spread > 0
                        else float("nan"))
    if upper_only:
        rng = np.random.default_rng(settings.seed)
        A_up, y_up = A[:n_up][:, upper_cols], y[:n_up]
        groups_up = _blocks(up, settings.bootstrap_block_s)
        reps = [np.linalg.lstsq(A_up[iu], y_up[iu], rcond=None)[0] for iu in (
            _resample(groups_up, up, rng)
            for _ in range(settings.bootstrap if bootstrap is None else bootstrap))]
        values, ses = [], []
        for c in range(nc):
            v = {n: math.nan for n in FIT_NAMES}
            se = dict(v)
            for n in UPPER_NAMES:
                if n in fixed(c):
                    v[n] = fixed(c)[n]
                    continue
                k = upper_cols.index(lin.index[(n, c)])
                v[n] = float(x_up[k])
                se[n] = float(np.std([r[k] for r in reps], ddof=1)) if len(reps) > 1 \
                    else math.nan
            values.append(v)
            ses.append(se)
        return EquationErrorFit(values, ses, s_up, math.nan, n_up, 0, pd.DataFrame(), held,
                                unresolved, r2_upper)
    known_lower = [fixed(c) for c in range(nc)]
    for c in range(nc):
        for n in UPPER_NAMES:
            if n not in known_lower[c]:
                known_lower[c][n] = float(x_up[upper_cols.index(lin.index[(n, c)])])

    def lower_columns() -> list[int]:
        return sorted({lin.index[(n, c)] for n in ("J_A", "T_cl", "dT_l", "b_l")
                       for c in range(nc) if n not in known[c]})

    lower_cols = lower_columns()

    def solve_lower(z):
        om, de = unpack_nl(z)
        A, y = _design(up, lo, lin, known_lower, _stribeck_integrals(lo, om, de))
        A_lo, y_lo = A[n_up:][:, lower_cols], y[n_up:]
        x, *_ = np.linalg.lstsq(A_lo, y_lo, rcond=None)
        return x, A_lo @ x - y_lo, A_lo, y_lo

    def unpack_nl(z):
        om = np.array([math.exp(z[nl.index[("omega_sl", c)]]) for c in range(nc)])
        de = np.array([math.exp(z[nl.index[("delta_sl", c)]]) for c in range(nc)])
        return om, de

    def shape_fixed(k: int) -> bool:
        name, which = nl.labels[k]
        conds = range(nc) if which == "shared" else [int(which)]
        return all(name in fixed(c) for c in conds)

    def start_of(k: int) -> float:
        name, which = nl.labels[k]
        c = 0 if which == "shared" else int(which)
        return math.log(fixed(c).get(name, getattr(NOMINAL, name)))

    def fit_shape():
        """The Stribeck shape (logarithms) by variable projection, and the standard errors of
        the logarithms from the Jacobian (NaN where held)."""
        z0 = np.array([start_of(k) for k in range(nl.size)])
        free_z = np.array([not shape_fixed(k) for k in range(nl.size)])
        se_log = np.full(nl.size, np.nan)
        if not free_z.any():
            return z0, se_log

        def residual(zf):
            z = z0.copy()
            z[free_z] = zf
            return solve_lower(z)[1]

        # The grid sets every shape parameter; the held ones stay at their value.
        zf = _grid_start(lambda z: solve_lower(np.where(free_z, z, z0))[1], z0, nl,
                         nc)[free_z]
        lo_b = np.log([0.01 if n == "omega_sl" else 0.5 for n, _ in nl.labels])[free_z]
        hi_b = np.log([100.0 if n == "omega_sl" else 6.0 for n, _ in nl.labels])[free_z]
        z = z0.copy()
        opt = least_squares(residual, np.clip(zf, lo_b + 1e-9, hi_b - 1e-9),
                            bounds=(lo_b, hi_b), method="trf")
        z[free_z] = opt.x
        dof = max(opt.fun.size - int(free_z.sum()) - len(lower_cols), 1)
        cov = float(opt.fun @ opt.fun) / dof * np.linalg.pinv(opt.jac.T @ opt.jac)
        se_log[free_z] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        return z, se_log

    z, se_log = fit_shape()
    x_lo, res_lo, A_lo, y_lo = solve_lower(z)
    x = np.zeros(lin.size)
    x[upper_cols] = x_up
    x[lower_cols] = x_lo
    values = _unpack_linear(x, z, lin, nl, [fixed(c) for c in range(nc)], nc)

    # Block bootstrap over slip phases (clusters) for the standard errors.
    # (The nonlinear parameters are held at their estimate: their spread is left to stage 2.)
    rng = np.random.default_rng(settings.seed)
    A_up, y_up = A[:n_up][:, upper_cols], y[:n_up]
    groups_up = _blocks(up, settings.bootstrap_block_s)
    groups_lo = _blocks(lo, settings.bootstrap_block_s)

    def replicates(z, x_lo_cols, A_lo, y_lo, n_rep):
        reps = []
        for _ in range(n_rep):
            iu, il = _resample(groups_up, up, rng), _resample(groups_lo, lo, rng)
            xb = np.zeros(lin.size)
            xb[upper_cols] = np.linalg.lstsq(A_up[iu], y_up[iu], rcond=None)[0]
            xb[x_lo_cols] = np.linalg.lstsq(A_lo[il], y_lo[il], rcond=None)[0]
            reps.append(_unpack_linear(xb, z, lin, nl, [fixed(c) for c in range(nc)], nc))
        return reps

    n_rep = settings.bootstrap if bootstrap is None else bootstrap
    reps = replicates(z, lower_cols, A_lo, y_lo, n_rep)
    # No measurable Stribeck drop: the shape of a drop that is not there is not determined.
    reshape = False
    for c in range(nc):
        drop = values[c]["T_sl"] - values[c]["T_cl"]
        se = (float(np.std([r[c]["T_sl"] - r[c]["T_cl"] for r in reps], ddof=1))
              if len(reps) > 1 else float("nan"))
        flat = _stribeck_indistinct(A_lo, lower_cols, lin, c)
        vague = [f"log {n} +- {se_log[nl.index[(n, c)]]:.2g}" for n in _NONLINEAR
                 if se_log[nl.index[(n, c)]] > MAX_LOG_SE]
        if flat:
            why = ("the Stribeck term cannot be told from the Coulomb level over the measured "
                   "velocities of the lower disc")
        elif np.isfinite(se) and abs(drop) <= 2.0 * se:
            why = (f"no measurable Stribeck drop: T_sl - T_cl = {drop:.3g} +- {se:.2g} N m is "
                   "within two standard errors of 0")
        elif abs(drop) < MIN_DROP * abs(values[c]["T_sl"]):
            why = (f"no Stribeck drop that matters: T_sl - T_cl = {drop:.3g} N m is below "
                   f"{MIN_DROP:.0%} of the static level T_sl")
        elif vague:
            why = (f"the Stribeck drop T_sl - T_cl = {drop:.3g} N m is too small for the data "
                   f"to fix its shape ({', '.join(vague)}: beyond a factor e)")
        else:
            continue
        for name in _NONLINEAR:
            if name not in fixed(c) and holdable(name, defaults):
                value, held_at = held_value(name, defaults)
                held[c][name] = Undetermined(value, held_at, why + ", so the shape of the drop "
                                             f"({name}) is not determined")
                reshape = True
    if reshape:  # refit at the held shape
        known_lower = [{**known_lower[c], **{n: h.value for n, h in held[c].items()}}
                       for c in range(nc)]
        z, _ = fit_shape()
        x_lo, res_lo, A_lo, y_lo = solve_lower(z)
        x[lower_cols] = x_lo
        values = _unpack_linear(x, z, lin, nl, [fixed(c) for c in range(nc)], nc)
        reps = replicates(z, lower_cols, A_lo, y_lo, n_rep)
    s_lo = float(np.sqrt(np.mean(res_lo**2)))
    ses = [{name: float(np.std([r[c][name] for r in reps], ddof=1)) if len(reps) > 1
            else float("nan") for name in FIT_NAMES} for c in range(nc)]

    om, de = unpack_nl(z)
    samples = _friction_samples(lo, values, conditions, om, de)
    return EquationErrorFit(values, ses, float(s_up), float(s_lo), len(up.I0), len(lo.I0),
                            samples, held, unresolved, r2_upper)


def _stribeck_indistinct(A_lo: FloatArray, cols: Sequence[int], lin: _Layout, c: int) -> bool:
    """Whether condition ``c``'s Stribeck column is (nearly) a multiple of its Coulomb column
    over the data (the fitted shape put the whole drop beyond, or below, every measured
    velocity): then the drop and its shape are not determined separately."""
    key = ("dT_l", c), ("T_cl", c)
    if any(k not in lin.index or lin.index[k] not in cols for k in key):
        return False
    sub = A_lo[:, [cols.index(lin.index[k]) for k in key]]
    return bool(null_directions(sub, ["dT_l", "T_cl"]))


def _blocks(win: _Windows, block_s: float) -> list[npt.NDArray[np.int64]]:
    """Bootstrap blocks: the windows of one slip phase within ``block_s`` of each other."""
    key = win.segment * 10**6 + np.floor(win.t_mid / block_s).astype(np.int64)
    order = np.argsort(key, kind="stable")
    cuts = np.flatnonzero(np.diff(key[order])) + 1
    return np.split(order, cuts) if key.size else []


def _resample(blocks: Sequence[npt.NDArray[np.int64]], win: _Windows,
              rng: np.random.Generator) -> npt.NDArray[np.int64]:
    """One bootstrap replicate's windows: blocks drawn with replacement within each stratum of
    condition and slip direction (a replicate without the few windows of one direction would
    not determine that direction's level, and its pseudo-inverse guess would inflate the
    spread of every replicate's estimates)."""
    strata: dict[tuple[int, float], list[int]] = {}
    for k, b in enumerate(blocks):
        strata.setdefault((int(win.condition[b[0]]), float(win.direction[b[0]])), []).append(k)
    picks = [blocks[k] for members in strata.values()
             for k in rng.choice(members, size=len(members))]
    return np.concatenate(picks) if picks else np.zeros(0, np.int64)


def _grid_start(residual, z0, nl: _Layout, nc: int):
    """A coarse grid over (omega_sl, delta_sl), per condition, for a safe start of the
    variable-projection fit (its cost has shallow valleys)."""
    best, best_cost = z0.copy(), np.sum(residual(z0) ** 2)
    for om in np.geomspace(0.2, 10.0, 9):
        for de in (0.8, 1.2, 1.6, 2.0, 2.5, 3.0, 4.0):
            z = z0.copy()
            for c in range(nc):
                z[nl.index[("omega_sl", c)]] = math.log(om)
                z[nl.index[("delta_sl", c)]] = math.log(de)
            cost = np.sum(residual(z) ** 2)
            if cost < best_cost:
                best, best_cost = z, cost
    return best


def _unpack_linear(x, z, lin: _Layout, nl: _Layout, known, nc) -> list[dict[str, float]]:
    """Per condition: every FIT_NAME from the linear solution ``x`` (with ``dT_l = T_sl -
    T_cl``) and the nonlinear parameters ``z`` (logarithms), known values as given."""
    out = []
    for c in range(nc):
        v = {n: known[c][n] if n in known[c] else float(x[lin.index[(n, c)]])
             for n in _LINEAR}
        v["T_sl"] = v["T_cl"] + v.pop("dT_l")
        for n in _NONLINEAR:
            v[n] = known[c][n] if n in known[c] else math.exp(z[nl.index[(n, c)]])
        out.append({n: float(v[n]) for n in FIT_NAMES})
    return out


def _friction_samples(lo: _Windows, values, conditions, om, de) -> pd.DataFrame:
    """Per lower-disc window: phi-weighted mean velocity and friction torque, measured (from
    the equation of motion in weak form) and modelled."""
    rows = []
    stribeck = _stribeck_integrals(lo, om, de)
    for i in range(len(lo.I0)):
        c = int(lo.condition[i])
        v = values[c]
        I0 = lo.I0[i]
        measured = -(v["J_A"] * lo.I2[i] + v["k_theta"] * lo.Ialpha[i]) / I0
        omega = -lo.I1[i] / I0
        s = lo.direction[i]
        model_t = (s * v["T_cl"] + s * (v["T_sl"] - v["T_cl"]) * stribeck[i] / I0
                   + v["b_l"] * omega)
        rows.append({"condition": conditions[c], "run": lo.run[i], "t": lo.t_mid[i],
                     "omega_l": omega, "T_fl_measured": measured, "T_fl_model": model_t})
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------
# Stage 2: output error by multiple shooting
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Segment:
    """A stretch of one run simulated from its measured initial state."""

    condition: int
    run: str
    i0: int
    i1: int
    t_eval: FloatArray
    theta_u: FloatArray
    theta_l: FloatArray
    y0: FloatArray  # alpha, omega_u, omega_l, theta_u, W_motor, W_diss
    lower_at_rest: bool
    upper_at_rest: bool
    u_times: FloatArray
    u_values: FloatArray


def make_segments(prepared: Sequence[Prepared], cond_index: Mapping[str, int],
                  settings: IdentificationSettings) -> list[Segment]:
    """One segment per lower-disc slip phase (from just before break-away into the next stick)
    and ``horizon_s`` windows in long slip-only stretches; at most ``max_segments_per_run``
    per run, spread evenly."""
    out = []
    for r in prepared:
        dt = float(np.median(np.diff(r.t)))
        pre = int(round(settings.pre_break_s / dt))
        horizon = int(round(settings.horizon_s / dt))
        spans = []
        sticks = _intervals(r.rest_l)
        for k, (s0, s1) in enumerate(sticks):
            if s1 >= len(r.t) - 2:
                continue
            start = max(s0, s1 - pre)
            nxt = sticks[k + 1][0] if k + 1 < len(sticks) else len(r.t) - 1
            end = min(len(r.t) - 1, nxt + pre)
            if end - start > 10:
                spans.append((start, end))
        for g0, g1 in _intervals(~r.rest_l):
            a = g0 + 5
            while a + horizon < g1 - 5:
                spans.append((a, a + horizon))
                a += 2 * horizon
        spans.sort()
        if len(spans) > settings.max_segments_per_run:
            pick = np.linspace(0, len(spans) - 1, settings.max_segments_per_run).round()
            spans = [spans[int(i)] for i in np.unique(pick)]
        for i0, i1 in spans:
            sl = slice(i0, i1 + 1, settings.decimate)
            t_eval = r.t[sl].copy()
            if t_eval[-1] != r.t[i1]:
                t_eval = np.append(t_eval, r.t[i1])
                th_u = np.append(r.theta_u[sl], r.theta_u[i1])
                th_l = np.append(r.theta_l[sl], r.theta_l[i1])
            else:
                th_u, th_l = r.theta_u[sl].copy(), r.theta_l[sl].copy()
            lower_rest = bool(r.rest_l[i0])
            upper_rest = bool(r.rest_u[i0])
            y0 = np.array([r.alpha[i0], 0.0 if upper_rest else r.omega_u[i0],
                           0.0 if lower_rest else r.omega_l[i0], r.theta_u[i0], 0.0, 0.0])
            k = np.searchsorted(r.u_times, r.t[i0], side="right") - 1
            u_times = np.concatenate([[r.t[i0]], r.u_times[k + 1:]])
            u_values = np.concatenate([[r.u_values[k]], r.u_values[k + 1:]])
            keep = u_times <= r.t[i1]
            out.append(Segment(cond_index[r.condition], r.run, i0, i1, t_eval, th_u, th_l, y0,
                               lower_rest, upper_rest, u_times[keep], u_values[keep]))
    return out


def _mode(at_rest: bool, omega: float, T_req: float, lo: float, hi: float) -> int:
    if not at_rest and omega != 0.0:
        return 1 if omega > 0 else -1
    return 1 if T_req > hi else (-1 if T_req < lo else 0)


def simulate_segment(seg: Segment, v: Mapping[str, float], rtol: float,
                     correction: Sequence[float] = (0.0, 0.0, 0.0)) -> FloatArray:
    """Simulated ``[theta_u, theta_l]`` at the segment's samples (shape (n, 2)), from the
    measured initial state plus ``correction`` of ``(alpha, omega_u, omega_l)``."""
    y0 = seg.y0.copy()
    y0[:3] += correction
    u0 = seg.u_values[0]
    coupling = v["k_theta"] * y0[0]
    lim_u = (-(v["T_su"] - v["dT_su"]), v["T_su"] + v["dT_su"])
    modes = np.array([
        _mode(seg.upper_at_rest, y0[1], v["k_m"] * u0 + coupling, *lim_u),
        _mode(seg.lower_at_rest, y0[2], -coupling, -v["T_sl"], v["T_sl"]),
    ], dtype=np.int64)
    # Steepest Stribeck slope, bounded by (T_sl - T_cl) delta_sl / omega_sl.
    stribeck = abs(v["T_sl"] - v["T_cl"]) * v["delta_sl"] / v["omega_sl"]
    max_step = _sim.max_step_from_rates(v["J_u"], v["J_A"], v["k_theta"],
                                        v["b_u"] + abs(v["db_u"]), v["b_l"] + stribeck)
    if modes[0] == 0:
        y0[1] = 0.0
    if modes[1] == 0:
        y0[2] = 0.0
    out = _sim.integrate(_sim.KernelModel.paper(v), y0, modes, seg.u_times, seg.u_values,
                         seg.t_eval, t0=seg.t_eval[0], t_end=seg.t_eval[-1], rtol=rtol,
                         atol=rtol * 1e-3, max_step=max_step, max_steps=2_000_000,
                         switch_capacity=4096)
    y = out.y
    return np.column_stack([y[:, 3], y[:, 3] + y[:, 0]])


@dataclass(frozen=True, slots=True)
class IdentificationResult:
    """Identified parameters of a group of conditions fitted together, with uncertainty and
    fit statistics (index ``c`` over :attr:`conditions`).

    ``held``: per condition, the parameters the data do not determine, held at a documented
    value (never reported with a standard error); ``undetermined``: directions that the
    output-error fit's Jacobian did not determine (empty for a usable fit).
    """

    conditions: tuple[str, ...]
    values: list[dict[str, float]]
    standard_errors: list[dict[str, dict[str, float]]]  # name -> {jacobian, bootstrap}
    correlations: list[pd.DataFrame]
    statistics: list[dict[str, float]]
    shared: tuple[str, ...]
    known: list[dict[str, float]]
    equation_error: EquationErrorFit
    warnings: list[list[str]] = field(default_factory=list)
    held: list[dict[str, Undetermined]] = field(default_factory=list)
    undetermined: list = field(default_factory=list)

    def parameters(self, c: int) -> Parameters:
        v = {**self.values[c], **self.known[c]}
        full = {name: v.get(name, getattr(NOMINAL, name)) for name in UNITS}
        return Parameters(**full, name=self.conditions[c])

    def to_dict(self, c: int) -> dict[str, object]:
        """The ``results/conditions/<condition>/params.json`` document of condition ``c``."""
        params = {}
        v = {**self.values[c], **self.known[c]}
        held = self.held[c] if self.held else {}
        for name in UNITS:
            value = v.get(name, 0.0 if name == "c_theta" else getattr(NOMINAL, name))
            entry: dict[str, object] = {"value": float(value), "unit": UNITS[name]}
            if name in self.known[c]:
                entry["status"] = "known"
            elif name in held:
                h = held[name]
                entry.update(value=h.value, status="undetermined", reason=h.reason,
                             held_at=h.held_at, standard_error=None, ci95=None)
            elif name in self.values[c]:
                se = self.standard_errors[c][name]
                s = _larger(se)
                entry.update(
                    status="shared" if name in self.shared else "per condition",
                    standard_error=s, ci95=[value - 1.96 * s, value + 1.96 * s],
                    standard_error_jacobian=_finite_or_none(se["jacobian"]),
                    standard_error_bootstrap=_finite_or_none(se["bootstrap"]),
                    relative_standard_error=s / abs(value) if value else float("inf"),
                )
            else:
                entry["status"] = "fixed (not in the model fitted)"
            params[name] = entry
        corr = self.correlations[c]
        return {
            "name": self.conditions[c],
            "parameters": params,
            "undetermined": {n: h.reason for n, h in held.items()},
            "statistics": self.statistics[c],
            "correlations": {a: {b: float(corr.loc[a, b]) for b in corr.columns}
                             for a in corr.index},
            "warnings": self.warnings[c],
        }


def _larger(se: Mapping[str, float]) -> float:
    """The larger of the Jacobian and bootstrap standard errors (ignoring a missing one)."""
    return max([x for x in (se["jacobian"], se["bootstrap"]) if np.isfinite(x)] or [np.nan])


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


#: Fewest weak-form windows per disc with which a condition can support the fit: several per
#: parameter of each disc's equation (six for the upper disc).
MIN_WINDOWS = 30
#: Fewest encoder counts the angle of a disc must span in some run for the disc to have moved
#: (a quiet encoder dithers by one count; noise on a disconnected one by a few).
MIN_MOTION_COUNTS = 20
#: Smallest share of the variation of the motor torque across the upper disc's windows that a
#: condition's own weak-form fit must explain (a real set-up explains well over 90 %).
MIN_R2_UPPER = 0.5
#: Level of the consistency test of the shared parameters (Bonferroni over the parameters).
CONSISTENCY_ALPHA = 1e-3
#: Smallest relative difference of a shared parameter that the consistency test counts
#: (see :func:`consistency`).
CONSISTENCY_MARGIN = 0.01


@dataclass(frozen=True, slots=True)
class Screening:
    """Can a condition support the fit, and what its own weak-form fit says.

    ``problems``: why the condition cannot be identified at all (empty if it can);
    ``windows_upper``, ``windows_lower``: weak-form windows per disc; ``motion_counts``: per
    disc, the largest span of its angle in any run [encoder counts]; ``solo``: stage 1 fitted
    to this condition alone (every parameter per condition), None when not usable.
    """

    condition: str
    problems: tuple[str, ...]
    windows_upper: int
    windows_lower: int
    motion_counts: dict[str, float]
    solo: EquationErrorFit | None = None

    @property
    def usable(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict[str, object]:
        return {"usable": self.usable, "problems": list(self.problems),
                "weak_form_windows": {"upper": self.windows_upper, "lower": self.windows_lower},
                "motion_counts": self.motion_counts,
                "r2_upper": self.solo.r2_upper[0] if self.solo else None}


def screen_condition(condition: Condition, prepared: Sequence[Prepared],
                     settings: IdentificationSettings,
                     defaults: Mapping[str, float] | None = None) -> Screening:
    """Whether one condition can support the fit (module docstring, "Isolation"): its discs
    move, they slip long enough for the weak form, and its own fit is physical and explains
    the motor torque."""
    known = {k: float(v) for k, v in condition.info.known.items()}
    problems: list[str] = []
    if not set(known) & (set(UNITS) - {"omega_sl", "delta_sl"}):
        problems.append("`known` in condition.yaml fixes no torque/inertia scale (e.g. k_m)")
    motion, windows = {}, {"upper": 0, "lower": 0}

    def too_few(disc: str) -> str:
        return (f"no slip phases of the {disc} disc long enough for the weak form: "
                f"{windows[disc]} windows of {settings.window_s} s, at least {MIN_WINDOWS} "
                "needed")

    for disc in ("upper", "lower"):
        spans = [float(np.ptp(r.theta_u if disc == "upper" else r.theta_l))
                 / (r.quantum_u if disc == "upper" else r.quantum_l) for r in prepared]
        motion[disc] = max(spans, default=0.0)
        if motion[disc] < MIN_MOTION_COUNTS:
            problems.append(
                f"no motion: the {disc} disc's angle never spans more than "
                f"{motion[disc]:.0f} encoder counts in any run ({MIN_MOTION_COUNTS} needed); "
                "the logs hold noise, not rotation (disconnected encoder, motor off?)")
    if not problems:
        windows["lower"] = sum(sum(1 for _ in window_spans(r, "lower", window_length(
            r, settings.window_s))) for r in prepared)
        if windows["lower"] < MIN_WINDOWS:
            problems.append(too_few("lower"))
    if problems:
        return Screening(condition.id, tuple(problems), windows["upper"], windows["lower"],
                         motion)
    alone = dataclasses.replace(settings, shared=())
    try:
        solo = fit_equation_error(prepared, [condition.id], [known], alone, defaults=defaults,
                                  bootstrap=min(settings.bootstrap, 200), upper_only=True)
    except (ValueError, np.linalg.LinAlgError) as err:
        problems.append(f"its own weak-form fit fails: {err}")
        return Screening(condition.id, tuple(problems), windows["upper"], windows["lower"],
                         motion)
    windows["upper"] = solo.n_windows_upper
    if windows["upper"] < MIN_WINDOWS:
        problems.append(too_few("upper"))
    v = solo.values[0]
    bad = [f"{n} = {v[n]:.3g}" for n in ("J_u", "k_theta") if not v[n] > 0]
    if bad:
        problems.append("its own weak-form fit is not physical (" + ", ".join(bad) + "): the "
                        "logs do not follow the model's equations of motion")
    if solo.unresolved[0]:
        problems.append(solo.unresolved[0][0])
    r2 = solo.r2_upper[0]
    if np.isfinite(r2) and r2 < MIN_R2_UPPER:
        problems.append(f"its own fit explains only {max(r2, 0.0):.0%} of the variation of the "
                        f"motor torque across the upper disc's windows ({MIN_R2_UPPER:.0%} "
                        "needed): the angles do not respond to the voltage as a driven disc "
                        "does")
    return Screening(condition.id, tuple(problems), windows["upper"], windows["lower"], motion,
                     None if problems else solo)


def consistency(screenings: Sequence[Screening], shared: Sequence[str],
                alpha: float = CONSISTENCY_ALPHA, margin: float = CONSISTENCY_MARGIN
                ) -> tuple[list[str], dict[str, str]]:
    """Which conditions may share the ``shared`` parameters of the drive side (the upper
    disc and the string: the same hardware in every condition, which changes the brake).

    Each condition's own weak-form estimate of such a parameter is compared with the
    inverse-variance mean of the others' (standard errors from the block bootstrap):
    inconsistent when ``|z|`` exceeds the two-sided level ``alpha`` with Bonferroni over the
    parameters tested *and* the difference exceeds ``margin`` of the parameter (of its level,
    for an asymmetry). The margin keeps the test to what the sharing is about, one set-up:
    the data pin these parameters to 1e-4 relative, finer than the model's own misfit moves
    them between conditions (a hidden friction effect shifts ``k_theta`` by about 1e-3),
    while another set-up or a wrong ``known`` scale moves them by percents. The worst offender
    is removed while three or more conditions remain; two that disagree are both identified
    alone (which one is right cannot be told). The lower disc's parameters (``J_A``) are not
    tested: the friction model's misfit biases them per condition (3 % on the shipped data).

    Returns the names that share and, for the others, why they do not.
    """
    from scipy.stats import norm

    tested = [n for n in shared if n in UPPER_NAMES]
    group = [sc for sc in screenings if sc.solo is not None]
    apart: dict[str, str] = {}
    level_of = {"dT_su": "T_su", "db_u": "b_u"}

    def deviations(sc: Screening, others: Sequence[Screening]) -> dict[str, tuple[float, float]]:
        """name -> (z, relative difference) of ``sc`` against the others."""
        out = {}
        v, se = sc.solo.values[0], sc.solo.standard_errors[0]
        for name in tested:
            if name in sc.solo.held[0] or not (np.isfinite(se[name]) and se[name] > 0):
                continue
            pairs = [(o.solo.values[0][name], o.solo.standard_errors[0][name]) for o in others
                     if name not in o.solo.held[0]]
            pairs = [(x, e) for x, e in pairs if np.isfinite(e) and e > 0]
            if not pairs:
                continue
            w = np.array([1.0 / e**2 for _, e in pairs])
            mean = float(np.sum(w * np.array([x for x, _ in pairs])) / np.sum(w))
            z = (v[name] - mean) / math.sqrt(se[name] ** 2 + 1.0 / float(np.sum(w)))
            scale = abs(v[level_of.get(name, name)]) or 1.0
            out[name] = (z, abs(v[name] - mean) / scale)
        return out

    while len(group) >= 2:
        worst, worst_ratio, worst_name, worst_dev = None, 1.0, "", (0.0, 0.0)
        for sc in group:
            dev = deviations(sc, [o for o in group if o is not sc])
            if not dev:
                continue
            crit = float(norm.isf(alpha / (2 * len(dev))))
            for name, (z, rel) in dev.items():
                ratio = abs(z) / crit
                if rel > margin and ratio > worst_ratio:
                    worst, worst_ratio, worst_name, worst_dev = sc, ratio, name, (z, rel)
        if worst is None:
            break
        text = (f"its estimate of the shared {worst_name} differs from the other conditions' "
                f"by {worst_dev[1]:.1%} (z = {worst_dev[0]:+.1f}: beyond the two-sided {alpha:g} "
                f"level with Bonferroni over {len(tested)} parameters, and beyond the "
                f"{margin:.0%} that one set-up allows)")
        if len(group) == 2:
            for sc in group:
                apart[sc.condition] = ("the two conditions disagree on the shared parameters, "
                                       "and which one is right cannot be told: " + text)
            group = []
            break
        apart[worst.condition] = text
        group = [sc for sc in group if sc is not worst]
    return [sc.condition for sc in group], apart


@dataclass(frozen=True)
class Identification:
    """Every condition's identification: screened, grouped, fitted.

    ``status[name]`` is ``"joint"`` (fitted with the other conditions, sharing
    ``settings.shared``), ``"alone"`` (quarantined from the joint estimate and fitted on its
    own; ``notes`` says why) or ``"failed"`` (cannot be identified; ``notes`` says why).
    Conditions are indexed ``c`` in the order given.
    """

    conditions: tuple[str, ...]
    screening: dict[str, Screening]
    status: dict[str, str]
    notes: dict[str, str]
    groups: tuple[IdentificationResult, ...]
    settings: IdentificationSettings

    def _where(self, c: int) -> tuple[IdentificationResult, int] | None:
        name = self.conditions[c]
        for g in self.groups:
            if name in g.conditions:
                return g, g.conditions.index(name)
        return None

    def identified(self, c: int) -> bool:
        return self._where(c) is not None

    @property
    def values(self) -> list[dict[str, float] | None]:
        out = []
        for c in range(len(self.conditions)):
            where = self._where(c)
            out.append(where[0].values[where[1]] if where else None)
        return out

    @property
    def warnings(self) -> list[list[str]]:
        out = []
        for c in range(len(self.conditions)):
            where = self._where(c)
            out.append(where[0].warnings[where[1]] if where else [])
        return out

    def parameters(self, c: int) -> Parameters:
        where = self._where(c)
        if where is None:
            raise ValueError(f"condition {self.conditions[c]!r} was not identified: "
                             f"{self.notes.get(self.conditions[c], '')}")
        return where[0].parameters(where[1])

    def to_dict(self, c: int) -> dict[str, object]:
        """The ``params.json`` document of condition ``c``; a condition that could not be
        identified has ``status: failed``, the ``message`` why and no ``parameters``
        (:func:`stickslip.workflow.failure_of` recognises it)."""
        name = self.conditions[c]
        screening = self.screening[name].to_dict()
        where = self._where(c)
        if where is None:
            return {"name": name, "status": "failed", "stage": "identification",
                    "message": f"{name} cannot be identified: {self.notes.get(name, '')}",
                    "screening": screening}
        doc = where[0].to_dict(where[1])
        estimated = {"joint": "jointly with " + (", ".join(
            n for n in where[0].conditions if n != name) or "no other condition"),
            "alone": "on its own, quarantined from the joint estimate"}[self.status[name]]
        return {"name": name, "status": "identified", "estimated": estimated,
                "quarantine_reason": self.notes.get(name), **{
                    k: v for k, v in doc.items() if k != "name"}, "screening": screening}


def identify(conditions: Sequence[Condition], settings: IdentificationSettings | None = None
             ) -> Identification:
    """Identify every condition's model: screen each condition, fit those that may share
    parameters jointly and the others alone (stage 1, then stage 2 unless disabled).

    Parameters the data do not determine are held at ``settings.defaults`` or else at
    :data:`stickslip.identifiability.DEFAULTS`.
    """
    settings = settings or IdentificationSettings()
    defaults = settings.defaults
    names = tuple(c.id for c in conditions)
    prepared = {c.id: [prepare_run(c.id, r, settings) for r in c.runs] for c in conditions}
    log.info("prepared %d runs of %d conditions", sum(map(len, prepared.values())),
             len(conditions))
    screening = {c.id: screen_condition(c, prepared[c.id], settings, defaults)
                 for c in conditions}
    status: dict[str, str] = {}
    notes: dict[str, str] = {}
    for name, sc in screening.items():
        if not sc.usable:
            status[name], notes[name] = "failed", "; ".join(sc.problems)
            log.warning("%s cannot be identified: %s", name, notes[name])
    usable = [screening[n] for n in names if screening[n].usable]
    joint, apart = consistency(usable, settings.shared)
    for name, why in apart.items():
        log.warning("%s is quarantined from the joint estimate: %s", name, why)
    plan = ([(joint, settings)] if joint else []) + [
        ([name], dataclasses.replace(settings, shared=())) for name in apart]
    by_name = {c.id: c for c in conditions}
    groups = []
    for members, group_settings in plan:
        try:
            result = _identify_group([by_name[n] for n in members], prepared, group_settings,
                                     defaults)
        except _Unidentifiable as err:
            for n in members:
                status[n], notes[n] = "failed", str(err)
            log.warning("%s cannot be identified: %s", ", ".join(members), err)
            continue
        groups.append(result)
        for n in members:
            status[n] = "joint" if group_settings is settings else "alone"
            if n in apart:
                notes[n] = apart[n]
    return Identification(names, screening, status, notes, tuple(groups), settings)


class _Unidentifiable(ValueError):
    """The data of a group of conditions do not determine some parameter without a value to
    hold."""


def _identify_group(conditions: Sequence[Condition], prepared: Mapping[str, list[Prepared]],
                    settings: IdentificationSettings,
                    defaults: Mapping[str, float] | None) -> IdentificationResult:
    """Stages 1 and 2 for conditions fitted together (sharing ``settings.shared``)."""
    names = [c.id for c in conditions]
    cond_index = {n: i for i, n in enumerate(names)}
    known = [{k: float(v) for k, v in c.info.known.items()} for c in conditions]
    runs = [r for n in names for r in prepared[n]]
    ee = fit_equation_error(runs, names, known, settings, defaults=defaults)
    log.info("equation error: %d upper and %d lower windows (%s); held %s",
             ee.n_windows_upper, ee.n_windows_lower, ", ".join(names),
             {names[c]: sorted(h) for c, h in enumerate(ee.held) if h} or "none")
    if any(ee.unresolved):
        raise _Unidentifiable(next(u for u in ee.unresolved if u)[0])
    if not settings.output_error:
        ses = [{n: {"jacobian": float("nan"), "bootstrap": ee.standard_errors[c][n]}
                for n in FIT_NAMES if n not in known[c] and n not in ee.held[c]}
               for c in range(len(names))]
        stats = [{"stage": "equation_error", "rms_upper": ee.rms_upper,
                  "rms_lower": ee.rms_lower} for _ in names]
        corr = [pd.DataFrame() for _ in names]
        result = _finish(names, ee.values, ses, corr, stats, settings, known, ee)
    else:
        result = _output_error(runs, names, cond_index, known, ee, settings)
        if result.undetermined:
            # Directions the shooting equations leave open: hold what can be held, once.
            label_text = _label_text(names)
            held = [dict(h) for h in ee.held]
            for d in result.undetermined:
                options = [lab for lab in d.components if holdable(lab[0], defaults)]
                if not options:
                    raise _Unidentifiable(
                        f"the data do not determine the combination {d.text(label_text)}, "
                        "and none of its parameters has a value to hold")
                name, which = max(options, key=lambda lab: abs(d.components[lab]))
                value, why = held_value(name, defaults)
                for c in (range(len(names)) if which == "shared" else [int(which)]):
                    held[c][name] = Undetermined(value, why, (
                        f"the output-error fit determines only the combination "
                        f"{d.text(label_text)} (singular value {d.ratio:.1e} of the largest)"))
            ee = dataclasses.replace(ee, held=held)
            result = _output_error(runs, names, cond_index, known, ee, settings)
            if result.undetermined:
                raise _Unidentifiable("the data do not determine the combination "
                                      f"{result.undetermined[0].text(label_text)}")
    for c, name in enumerate(names):
        try:
            result.parameters(c)
        except ValueError as err:  # never hand a degenerate model downstream
            raise _Unidentifiable(f"the identified model of {name} is not physical: {err}"
                                  ) from None
    return result


def _output_error(prepared, names, cond_index, known, ee, settings) -> IdentificationResult:
    nc = len(names)
    # Held parameters (not determined by the data) are fixed like known ones.
    fixed = [{**known[c], **{n: h.value for n, h in ee.held[c].items()}} for c in range(nc)]
    segments = make_segments(prepared, cond_index, settings)
    free = [[n for n in FIT_NAMES if n not in fixed[c]] for c in range(nc)]
    all_free = sorted({n for f in free for n in f}, key=FIT_NAMES.index)
    lay = _Layout(all_free, [n for n in settings.shared if n in all_free], nc)
    n_g = lay.size
    # The upper disc is fitted as its forward and backward levels, T_cu(0+) = T_su + dT_su,
    # T_cu(0-) = T_su - dT_su (and b_u +- db_u): both must be >= 0 (simple bounds), and data in
    # one direction leave the other one visibly undetermined instead of hiding it in a clamp.
    # `to_physical` maps this internal vector to the paper's parameters (linear).
    to_physical = np.eye(n_g)
    lb = np.array([_LOWER_BOUNDS[name] for name, _ in lay.labels])
    ub = np.array([_UPPER_BOUNDS.get(name, np.inf) for name, _ in lay.labels])
    for level, asym in (("T_su", "dT_su"), ("b_u", "db_u")):
        pairs = {(lay.index[(level, c)], lay.index[(asym, c)]) for c in range(nc)
                 if (level, c) in lay.index and (asym, c) in lay.index}
        for kp, km in pairs:  # internal: kp = forward level, km = backward level
            to_physical[kp, [kp, km]] = 0.5
            to_physical[km, [kp, km]] = 0.5, -0.5
            lb[km] = 0.0
    g0_phys = np.zeros(n_g)
    for (name, c), k in lay.index.items():
        g0_phys[k] = ee.values[c][name]
    g0 = np.clip(np.linalg.solve(to_physical, g0_phys), lb, ub)
    q = [next((r.quantum_u, r.quantum_l) for r in prepared if r.condition == n) for n in names]

    def values_of(g, c):
        phys = to_physical @ g
        v = dict(fixed[c])
        for name in all_free:
            if name not in fixed[c]:
                v[name] = float(phys[lay.index[(name, c)]])
        for name in FIT_NAMES:
            v.setdefault(name, getattr(NOMINAL, name))
        return v

    # Multiple shooting: each segment's initial state is free too, started at the measured one
    # (quantised angles put the measured alpha up to two counts off, which shifts the simulated
    # break-away by milliseconds and the whole slip phase with it): corrections of alpha
    # [counts], omega_u and, where the lower disc slips at the start, omega_l [rad/s].
    n_d = [2 if seg.lower_at_rest else 3 for seg in segments]
    d = [np.zeros(k) for k in n_d]

    def seg_residual(i, vals, di):
        seg = segments[i]
        qu, ql = q[seg.condition]
        corr = (di[0] * ql, di[1], di[2] if di.size > 2 else 0.0)
        sim = simulate_segment(seg, vals[seg.condition], settings.rtol, corr)
        out = np.concatenate([(sim[1:, 0] - seg.theta_u[1:]) / qu,
                              (sim[1:, 1] - seg.theta_l[1:]) / ql])
        return np.nan_to_num(out, nan=1e6, posinf=1e6, neginf=-1e6)

    def all_residuals(g, d):
        vals = [values_of(g, c) for c in range(nc)]
        return [seg_residual(i, vals, d[i]) for i in range(len(segments))]

    # Columns of g that move together in one finite-difference pass: a parameter's copies in
    # different conditions touch disjoint segments.
    passes = {}
    for (name, _c), k in lay.index.items():
        passes.setdefault(name, set()).add(k)
    by_cond = [[i for i, sg in enumerate(segments) if sg.condition == c] for c in range(nc)]

    def jacobians(g, d, r):
        A = [np.zeros((ri.size, n_g)) for ri in r]
        B = [np.zeros((ri.size, k)) for ri, k in zip(r, n_d, strict=True)]
        for name, cols in passes.items():
            gp = g.copy()
            steps = {}
            for k in cols:
                h = 1e-5 * max(abs(g[k]), 1e-3)
                gp[k] += h
                steps[k] = h
            vals = [values_of(gp, c) for c in range(nc)]
            for k in cols:
                conds = [c for c in range(nc) if lay.index.get((name, c)) == k]
                for c in conds:
                    for i in by_cond[c]:
                        A[i][:, k] = (seg_residual(i, vals, d[i]) - r[i]) / steps[k]
        vals = [values_of(g, c) for c in range(nc)]
        for j in range(3):
            for i in range(len(segments)):
                if j < n_d[i]:
                    dp = d[i].copy()
                    h = 1e-5
                    dp[j] += h
                    B[i][:, j] = (seg_residual(i, vals, dp) - r[i]) / h
        return A, B

    def cost(r):
        return 0.5 * sum(float(ri @ ri) for ri in r)

    log.info("output error: %d segments, %d model parameters, Levenberg-Marquardt",
             len(segments), n_g)
    g = g0.copy()
    r = all_residuals(g, d)
    c0 = cost(r)
    lam = 1e-3
    n_iter = 0
    message = "maximum number of iterations reached"
    for n_iter in range(1, 41):
        A, B = jacobians(g, d, r)
        H_gg = sum(Ai.T @ Ai for Ai in A)
        b_g = sum(Ai.T @ ri for Ai, ri in zip(A, r, strict=True))
        improved = False
        while lam < 1e10:
            S = H_gg + lam * np.diag(np.diag(H_gg) + 1e-12)
            s_vec = b_g.copy()
            parts = []
            for Ai, Bi, ri in zip(A, B, r, strict=True):
                BtB = Bi.T @ Bi
                M_inv = np.linalg.pinv(BtB + lam * np.diag(np.diag(BtB) + 1e-12))
                AtB = Ai.T @ Bi
                S -= AtB @ M_inv @ AtB.T
                s_vec -= AtB @ M_inv @ (Bi.T @ ri)
                parts.append((M_inv, Bi.T @ ri, AtB))
            dg = -np.linalg.lstsq(S, s_vec, rcond=None)[0]
            g_new = np.clip(g + dg, lb, ub)
            dg = g_new - g
            d_new = [di - M_inv @ (btr + AtB.T @ dg)
                     for di, (M_inv, btr, AtB) in zip(d, parts, strict=True)]
            r_new = all_residuals(g_new, d_new)
            c_new = cost(r_new)
            if c_new < cost(r):
                improved = True
                rel = (cost(r) - c_new) / max(cost(r), 1e-300)
                g, d, r = g_new, d_new, r_new
                lam = max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
        log.info("output error: iteration %d, cost %.6g (start %.6g), lambda %.1e", n_iter,
                 cost(r), c0, lam)
        if not improved:
            message = "no further decrease of the cost"
            break
        if rel < 1e-7 or np.all(np.abs(dg) <= 1e-7 * np.maximum(np.abs(g), 1e-6)):
            message = "converged (relative cost decrease or step below tolerance)"
            break

    log.info("output error: %s after %d iterations; standard errors (Jacobian, %d bootstrap "
             "replicates)", message, n_iter, settings.bootstrap)
    # Standard errors: each segment's initial-state corrections are eliminated (Schur
    # complement), leaving its contribution S_i, g_i to the normal equations of the model
    # parameters.
    A, B = jacobians(g, d, r)
    n_res = sum(ri.size for ri in r)
    s2 = 2.0 * cost(r) / max(1, n_res - n_g - sum(n_d))
    S_i, g_i = [], []
    for Ai, Bi, ri in zip(A, B, r, strict=True):
        BtB_inv = np.linalg.pinv(Bi.T @ Bi)
        AtB = Ai.T @ Bi
        S_i.append(Ai.T @ Ai - AtB @ BtB_inv @ AtB.T)
        g_i.append(Ai.T @ ri - AtB @ BtB_inv @ (Bi.T @ ri))
    S_i, g_i = np.array(S_i), np.array(g_i)
    # After the fit: directions the shooting equations do not determine either.
    w, Q = np.linalg.eigh(0.5 * (S_i.sum(axis=0) + S_i.sum(axis=0).T))
    undetermined = null_directions(np.sqrt(np.clip(w, 0.0, None))[:, None] * Q.T, lay.labels)
    cov = to_physical @ (s2 * np.linalg.pinv(S_i.sum(axis=0))) @ to_physical.T
    se_jac = np.sqrt(np.clip(np.diag(cov), 0, None))
    # Block bootstrap over segments (one per slip phase: cycles), stratified by condition and
    # by the upper disc's direction: each replicate resamples whole segments and takes one
    # Gauss-Newton step from the optimum on them. (Resampling whole runs, or segments across
    # directions, would leave some replicates without the few segments that determine a
    # parameter, e.g. the negative staircase for the upper disc's asymmetry: their step is a
    # pseudo-inverse's guess, and one such replicate inflates the spread of all.)
    rng = np.random.default_rng(settings.seed)
    strata: dict[tuple[int, float], list[int]] = {}
    for i, seg in enumerate(segments):
        direction = float(np.sign(seg.theta_u[-1] - seg.theta_u[0]))
        strata.setdefault((seg.condition, direction), []).append(i)
    reps = []
    for _ in range(settings.bootstrap):
        pick = np.concatenate([rng.choice(group, size=len(group))
                               for group in strata.values()])
        reps.append(to_physical @ (g - np.linalg.lstsq(S_i[pick].sum(axis=0),
                                                       g_i[pick].sum(axis=0), rcond=None)[0]))
    se_boot = np.std(np.array(reps), axis=0, ddof=1) if reps else np.full(n_g, np.nan)
    dd = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    corr_all = cov / np.outer(dd, dd)
    values, ses, corrs, stats = [], [], [], []
    for c in range(nc):
        values.append({n: v for n, v in values_of(g, c).items() if n in FIT_NAMES})
        ses.append({n: {"jacobian": float(se_jac[lay.index[(n, c)]]),
                        "bootstrap": float(se_boot[lay.index[(n, c)]])} for n in free[c]})
        idx = [lay.index[(n, c)] for n in free[c]]
        corrs.append(pd.DataFrame(corr_all[np.ix_(idx, idx)], index=free[c], columns=free[c]))
        mine = [r[i] for i in by_cond[c]]
        upper = np.concatenate([ri[: ri.size // 2] for ri in mine])
        lower = np.concatenate([ri[ri.size // 2:] for ri in mine])
        stats.append({
            "stage": "output_error", "segments": len(by_cond[c]),
            "residuals": int(upper.size + lower.size),
            "rms_theta_u_counts": float(np.sqrt(np.mean(upper**2))),
            "rms_theta_l_counts": float(np.sqrt(np.mean(lower**2))),
            "optimizer": message, "iterations": n_iter,
            "equation_error_rms_upper": ee.rms_upper, "equation_error_rms_lower": ee.rms_lower,
            "equation_error_windows": ee.n_windows_upper + ee.n_windows_lower,
        })
    return _finish(names, values, ses, corrs, stats, settings, known, ee,
                   undetermined)


def _finish(names, values, ses, corrs, stats, settings, known, ee, undetermined=()
            ) -> IdentificationResult:
    warnings = []
    for c in range(len(names)):
        w = []
        for n, se in ses[c].items():
            s = _larger(se)
            if values[c][n] != 0 and s / abs(values[c][n]) > settings.poorly_determined:
                w.append(f"{n} is poorly determined by the data: relative standard error "
                         f"{s / abs(values[c][n]):.0%}")
        for disc in ("u", "l"):
            rms = stats[c].get(f"rms_theta_{disc}_counts", 0.0)
            if rms > MISFIT_COUNTS:
                w.append(f"the model does not reproduce the measured motion of the "
                         f"{'upper' if disc == 'u' else 'lower'} disc: residual RMS {rms:.3g} "
                         "encoder counts, where quantisation alone gives about 0.3: the "
                         "estimates are a compromise, and the data hold structure the model "
                         "lacks")
        corr = corrs[c]
        for i, a in enumerate(corr.index):
            for b in corr.columns[i + 1:]:
                if abs(corr.loc[a, b]) > 0.95:
                    w.append(f"{a} and {b} are strongly correlated ({corr.loc[a, b]:+.3f}): "
                             "the data determine a combination of them better than each")
        warnings.append(w)
    return IdentificationResult(tuple(names), values, ses, corrs, stats, settings.shared,
                                [dict(k) for k in known], ee, warnings,
                                [dict(h) for h in ee.held], list(undetermined))


# ---------------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------------
def result_document(result: Identification, settings: IdentificationSettings
                    ) -> dict[str, object]:
    """``results/identification/joint.json``: every condition's ``params.json`` document and
    the settings used."""
    return {"settings": dataclasses.asdict(settings),
            "conditions": {name: result.to_dict(c) for c, name in enumerate(result.conditions)}}


#: Columns of ``friction_samples.csv`` / ``friction_fit.csv``.
FRICTION_SAMPLE_COLUMNS = ("condition", "run", "t", "omega_l", "T_fl_measured", "T_fl_model")


def friction_fit_table(result: Identification) -> pd.DataFrame:
    """Measured lower-disc friction samples with the identified model's value (all identified
    conditions).

    Columns: ``condition``, ``run``, ``t`` [s] (window centre), ``omega_l`` [rad/s]
    (phi-weighted mean velocity of the window), ``T_fl_measured`` [N m] (phi-weighted mean
    friction torque from the equation of motion in weak form, with the identified ``J_A`` and
    ``k_theta``), ``T_fl_model`` [N m] (the identified friction law over the same window).
    """
    tables = []
    for group in result.groups:
        samples = group.equation_error.friction_samples.copy()
        if samples.empty:
            continue
        # Re-evaluate with the final (stage-2) parameters.
        for c, name in enumerate(group.conditions):
            sel = samples.condition == name
            law = group.parameters(c).lower_friction
            w = samples.loc[sel, "omega_l"].to_numpy()
            samples.loc[sel, "T_fl_model"] = law.T_c(w) * np.sign(w)
        tables.append(samples)
    if not tables:
        return pd.DataFrame(columns=list(FRICTION_SAMPLE_COLUMNS))
    order = {name: i for i, name in enumerate(result.conditions)}
    table = pd.concat(tables, ignore_index=True)
    return table.sort_values("condition", key=lambda col: col.map(order), kind="stable"
                             ).reset_index(drop=True)
    # Re-evaluate with the final (stage-2) parameters.
    for c, name in enumerate(result.conditions):
        sel = samples.condition == name
        law = result.parameters(c).lower_friction
        w = samples.loc[sel, "omega_l"].to_numpy()
        samples.loc[sel, "T_fl_model"] = law.T_c(w) * np.sign(w)
    return samples
