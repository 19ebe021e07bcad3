"""Stage 1 of the identification: the equation error in weak form (:mod:`stickslip.identify`,
item 1), over all conditions jointly.

The weak-form windows (:mod:`stickslip.weakform`) of every run give one linear equation per
window and disc; everything but the Stribeck shape ``omega_sl, delta_sl`` enters linearly, so
the shape is fitted by variable projection, the linear part solved exactly for each shape
(:func:`fit_equation_error`). Standard errors from a block bootstrap over slip phases. The
classical alternative with Savitzky-Golay derivatives (:func:`derivative_rows`) is kept for the
test that chose the weak form. :class:`ParameterLayout` places each condition's parameters in a
joint vector (stage 2 uses it too).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd
from numpy.lib.stride_tricks import sliding_window_view
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from ..model import NOMINAL, stribeck_decay
from ..signals import intervals, sample_interval, window_samples
from ..weakform import run_windows, window_length
from .identifiability import (
    RANK_TOLERANCE,
    Undetermined,
    held_value,
    holdable,
    null_directions,
    resolve,
)
from .prepare import Prepared
from .settings import (
    FIT_NAMES,
    MAX_LOG_SE,
    MIN_DROP,
    STRIBECK_SHAPE,
    UPPER_NAMES,
    IdentificationSettings,
)

FloatArray = npt.NDArray[np.float64]

#: The parameters that enter the weak-form equations linearly (``dT_l = T_sl - T_cl``), and
#: the Stribeck shape, fitted by variable projection.
_LINEAR = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u", "J_A", "T_cl", "dT_l", "b_l")
_NONLINEAR = STRIBECK_SHAPE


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
    def from_columns(cls, cols: dict[str, list], lengths: Sequence[int] | None = None
                     ) -> _Windows:
        """From lists per window; ``omega`` and ``weights`` may come in longer pieces, with
        ``lengths`` the samples of each window."""
        arr = {k: np.asarray(v, dtype=np.int64 if k in ("condition", "segment") else float)
               for k, v in cols.items() if k not in ("omega", "weights", "run")}
        if lengths is None:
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


def _windows(runs: Sequence[Prepared], disc: str, cond_index: Mapping[str, int],
             settings: IdentificationSettings, segment_offset: int = 0) -> _Windows:
    """The weak-form rows of one disc over ``runs``: the windows of each slip phase form one
    bootstrap cluster (``segment``, numbered on from ``segment_offset``)."""
    cols: dict[str, list] = {k: [] for k in _WINDOW_COLUMNS}
    lengths: list[int] = []
    seg = segment_offset
    for r in runs:
        m = window_length(r, settings.window_s)
        win = run_windows(r, disc, m)
        n = len(win)
        omega = r.omega_u if disc == "upper" else r.omega_l
        segment = seg + np.cumsum(np.diff(np.concatenate([[-1], win.phase])) != 0)
        seg = int(segment[-1]) if n else seg
        cols["condition"] += [cond_index[r.condition]] * n
        cols["segment"] += list(segment)
        for name in ("direction", "I0", "I2", "I1", "Ialpha", "Iu", "t_mid"):
            cols[name] += list(getattr(win, name))
        cols["omega"].append(sliding_window_view(omega, m)[win.start].ravel() if n
                             else np.zeros(0))
        cols["weights"].append(np.tile(win.weights, n))
        lengths += [m] * n
        cols["run"] += [r.run] * n
    return _Windows.from_columns(cols, lengths)


def derivative_rows(runs: Sequence[Prepared], disc: str, cond_index: Mapping[str, int],
                    settings: IdentificationSettings, segment_offset: int = 0) -> _Windows:
    """The classical alternative to the weak form: the equations of motion at each slip sample
    with Savitzky-Golay velocities and accelerations. Written as one-sample "windows" with
    ``I0 = 1, I2 = w', I1 = -w`` so that the same design matrix serves (kept for the test that
    chose the weak form, and for comparisons)."""
    cols: dict[str, list] = {k: [] for k in _WINDOW_COLUMNS}
    seg = segment_offset
    for r in runs:
        dt = sample_interval(r.t)
        w = window_samples(settings.velocity_window_s, dt, least=7)
        theta = r.theta_u if disc == "upper" else r.theta_l
        rest = r.rest_u if disc == "upper" else r.rest_l
        for i0, i1 in intervals(~rest):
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



class ParameterLayout:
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
    return win.window_sums(stribeck_decay(win.omega, omega_sl[cond], delta_sl[cond]))


def _design(up: _Windows, lo: _Windows, lin: ParameterLayout, known: list[dict[str, float]],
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



def labeller(conditions: Sequence[str]):
    """A function that names a label ``(name, "shared" or condition index)`` of a
    :class:`ParameterLayout` for a message: ``name`` or ``name[condition]``."""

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
    """Stage 1 (:mod:`stickslip.identify`, item 1) over all conditions jointly.

    Parameters the weak-form equations do not determine (:mod:`stickslip.identify.identifiability`)
    are held: first the upper disc's (asymmetries without runs in both directions), then the
    Stribeck shape where the data show no Stribeck drop. ``defaults``: values to hold them at
    instead of :data:`stickslip.identify.identifiability.DEFAULTS`. ``upper_only``: fit the upper
    disc's equation only (the lower disc's values are NaN), e.g. to screen a condition.
    """
    cond_index = {c: i for i, c in enumerate(conditions)}
    nc = len(conditions)
    known = [dict(k) for k in known]
    held: list[dict[str, Undetermined]] = [{} for _ in range(nc)]
    rows = {"weak_form": _windows, "derivatives": derivative_rows}[settings.equation_error]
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
    lin = ParameterLayout(_LINEAR, [n for n in settings.shared if n in _LINEAR], nc)
    nl = ParameterLayout(_NONLINEAR, [n for n in settings.shared if n in _NONLINEAR], nc)
    n_up = len(up.I0)
    label_text = labeller(conditions)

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
        boot_up = _BlockBootstrap(_blocks(up, settings.bootstrap_block_s), up, A_up, y_up)
        reps = [boot_up.replicate(rng)
                for _ in range(settings.bootstrap if bootstrap is None else bootstrap)]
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
    boot_up = _BlockBootstrap(_blocks(up, settings.bootstrap_block_s), up, A_up, y_up)
    blocks_lo = _blocks(lo, settings.bootstrap_block_s)

    def replicates(z, x_lo_cols, A_lo, y_lo, n_rep):
        boot_lo = _BlockBootstrap(blocks_lo, lo, A_lo, y_lo)
        reps = []
        for _ in range(n_rep):
            xb = np.zeros(lin.size)
            xb[upper_cols] = boot_up.replicate(rng)
            xb[x_lo_cols] = boot_lo.replicate(rng)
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



def _stribeck_indistinct(A_lo: FloatArray, cols: Sequence[int], lin: ParameterLayout, c: int
                         ) -> bool:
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


class _BlockBootstrap:
    """Least-squares replicates of ``A x = y`` over resampled bootstrap blocks of windows.

    Blocks are drawn with replacement within each stratum of condition and slip direction (a
    replicate without the few windows of one direction would not determine that direction's
    level, and its pseudo-inverse guess would inflate the spread of every replicate's
    estimates). Each block's normal equations are summed once, so a replicate costs a sum
    over blocks and a small solve, not a least-squares solve over all its windows.
    """

    def __init__(self, blocks: Sequence[npt.NDArray[np.int64]], win: _Windows,
                 A: FloatArray, y: FloatArray):
        strata: dict[tuple[int, float], list[int]] = {}
        for k, b in enumerate(blocks):
            key = (int(win.condition[b[0]]), float(win.direction[b[0]]))
            strata.setdefault(key, []).append(k)
        self.strata = [np.array(m) for m in strata.values()]
        self.gram = np.array([A[b].T @ A[b] for b in blocks]).reshape(-1, A.shape[1],
                                                                      A.shape[1])
        self.moment = np.array([A[b].T @ y[b] for b in blocks]).reshape(-1, A.shape[1])

    def replicate(self, rng: np.random.Generator) -> FloatArray:
        counts = np.zeros(len(self.gram))
        for members in self.strata:
            np.add.at(counts, rng.choice(members, size=len(members)), 1.0)
        G = np.tensordot(counts, self.gram, axes=1)
        h = counts @ self.moment
        # Columns scaled to unit diagonal: the solve then sees the data's conditioning.
        scale = np.sqrt(np.where(np.diag(G) > 0, np.diag(G), 1.0))
        return np.linalg.lstsq(G / np.outer(scale, scale), h / scale, rcond=None)[0] / scale


def _grid_start(residual, z0, nl: ParameterLayout, nc: int):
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


def _unpack_linear(x, z, lin: ParameterLayout, nl: ParameterLayout, known, nc
                   ) -> list[dict[str, float]]:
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

