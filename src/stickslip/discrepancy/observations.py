"""The equations of a condition: the weak form of both discs' equations of motion in slip
windows and the break-away equations, from every run (:func:`observations`)."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from ..identify import Prepared, prepare_run
from ..logs import Condition, Run
from ..signals import intervals
from ..weakform import run_windows, window_length
from .settings import DiscrepancySettings

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


#: The blocks of equations (:mod:`stickslip.discrepancy`): the upper and the lower disc's
#: equations of motion in slip windows, and one equation per break-away.
BLOCKS: tuple[str, ...] = ("upper", "lower", "breakaway")


def _start_times(runs: Sequence[Run]) -> FloatArray:
    """Each run's start on the condition's clock [s]: ``started_at`` when every run has it,
    else the runs back to back (no cooling between them)."""
    if all(r.started_at for r in runs):
        t0 = [datetime.fromisoformat(str(r.started_at)) for r in runs]
        return np.array([(t - t0[0]).total_seconds() for t in t0])
    ends = np.cumsum([float(r.t[-1] - r.t[0]) for r in runs])
    return np.concatenate([[0.0], ends[:-1]])


@dataclass
class EquationBlock:
    """One block of equations: fixed per-row columns and per-sample data for the rest."""

    run: npt.NDArray[np.int64]  # run index of each row
    unit: npt.NDArray[np.int64]  # test unit of each row: (run, stretch of unit_s seconds)
    fixed: dict[str, FloatArray]  # column name -> per-row value
    y: FloatArray  # right-hand side
    sample: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    wphi: FloatArray = field(default_factory=lambda: np.zeros(0))
    starts: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    direction: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def size(self) -> int:
        return len(self.y)

    def integral(self, values: FloatArray, weights: FloatArray | None = None) -> FloatArray:
        """Per window: ``sum(w phi x)`` of a per-sample signal (global sample index)."""
        if self.size == 0:
            return np.zeros(0)
        w = self.wphi if weights is None else weights
        return np.add.reduceat(w * values[self.sample], self.starts)


@dataclass
class Observations:
    """The equations of one condition (module docstring), and the samples they need.

    Per-sample arrays are the runs' samples concatenated: ``t`` is on the condition's clock.
    """

    condition: str
    runs: list[Prepared]
    purposes: list[str]
    k_m: float
    t: FloatArray
    run_of_sample: npt.NDArray[np.int64]
    omega_l: FloatArray
    omega_u: FloatArray
    theta_l: FloatArray
    alpha: FloatArray
    u: FloatArray
    dt: FloatArray  # sample interval of each sample's run
    first: npt.NDArray[np.int64]  # first sample of each run
    upper: EquationBlock
    lower: EquationBlock
    breakaway: EquationBlock
    stick_time: FloatArray  # per break-away [s]
    breakaway_sample: npt.NDArray[np.int64]

    @property
    def n_runs(self) -> int:
        return len(self.runs)

    def blocks(self) -> dict[str, EquationBlock]:
        return {b: getattr(self, b) for b in BLOCKS}

    def lag(self, signal: FloatArray, tau: float) -> FloatArray:
        """``tau dv/dt = signal - v`` within each run, from ``v = 0`` (runs start at rest)."""
        out = np.empty_like(signal)
        for k, i0 in enumerate(self.first):
            i1 = self.first[k + 1] if k + 1 < len(self.first) else signal.size
            e = math.exp(-self.dt[i0] / tau)
            # Trapezoidal input: unbiased for a signal sampled at the interval's ends.
            out[i0:i1] = lfilter([0.5 * (1 - e), 0.5 * (1 - e)], [1.0, -e], signal[i0:i1])
        return out

    def heat(self, power: FloatArray, tau: float) -> FloatArray:
        """The friction power low-passed with time constant ``tau`` over the condition's clock
        (cooling over the pauses), normalised to mean 1."""
        out = np.empty_like(power)
        state = 0.0
        for k, i0 in enumerate(self.first):
            i1 = self.first[k + 1] if k + 1 < len(self.first) else power.size
            if k:
                gap = self.t[i0] - self.t[i0 - 1]
                state *= math.exp(-max(gap, 0.0) / tau)
            e = math.exp(-self.dt[i0] / tau)
            zi = np.array([e * state])
            seg, _ = lfilter([1 - e], [1.0, -e], power[i0:i1], zi=zi)
            out[i0:i1] = seg
            state = float(seg[-1])
        mean = float(np.mean(out))
        return out / mean if mean > 0 else out


def observations(condition: Condition, k_m: float, settings: DiscrepancySettings | None = None
                 ) -> Observations:
    """The three blocks of equations of a condition (module docstring)."""
    settings = settings or DiscrepancySettings()
    ids = settings.identification()
    runs = [prepare_run(condition.id, r, ids) for r in condition.runs]
    starts = _start_times(condition.runs)
    first = np.cumsum([0] + [len(r.t) for r in runs[:-1]]).astype(np.int64)
    cat = {name: np.concatenate([getattr(r, name) for r in runs])
           for name in ("omega_l", "omega_u", "theta_l", "u")}
    alpha = np.concatenate([r.alpha for r in runs])
    t = np.concatenate([r.t - r.t[0] + s for r, s in zip(runs, starts, strict=True)])
    dt = np.concatenate([np.full(len(r.t), float(np.median(np.diff(r.t)))) for r in runs])
    run_of = np.concatenate([np.full(len(r.t), k) for k, r in enumerate(runs)])

    def unit(k: int, t: float) -> int:
        return k * 1_000_000 + int(t // settings.unit_s)

    def windows(disc: str) -> EquationBlock:
        rows: dict[str, list] = {k: [] for k in ("run", "unit", "dir", "I0", "I2", "I1", "Ia",
                                                  "Iu", "Ia1", "Iu1")}
        sample, wphi, sizes = [], [], []
        for k, r in enumerate(runs):
            m = window_length(r, settings.window_s)
            win = run_windows(r, disc, m, max(1, int(round(settings.stride * m))))
            rows["run"] += [k] * len(win)
            rows["unit"] += [unit(k, t_mid - r.t[0]) for t_mid in win.t_mid]
            for name, integral in (("dir", "direction"), ("I0", "I0"), ("I2", "I2"),
                                   ("I1", "I1"), ("Ia", "Ialpha"), ("Ia1", "Ialpha1"),
                                   ("Iu", "Iu"), ("Iu1", "Iu1")):
                rows[name] += list(getattr(win, integral))
            sample += [first[k] + np.arange(a, a + m) for a in win.start]
            wphi += [win.weights] * len(win)
            sizes += [m] * len(win)
        arr = {k: np.asarray(v, dtype=np.int64 if k in ("run", "unit") else float)
               for k, v in rows.items()}
        s = arr["dir"]
        omega_int = -arr["I1"]  # int omega phi
        if disc == "upper":
            fixed = {"J_u": arr["I2"], "k_theta": -arr["Ia"], "T_su": s * arr["I0"],
                     "dT_su": arr["I0"], "b_u": omega_int, "db_u": s * omega_int}
            y = k_m * arr["Iu"]
        else:
            fixed = {"J_A": arr["I2"], "k_theta": arr["Ia"], "T_cl": s * arr["I0"],
                     "b_l": omega_int}
            y = np.zeros(len(s))
        # int alpha_dot phi = -int alpha phi'; int u_dot phi = -int u phi'
        fixed["_alpha_dot"] = -arr["Ia1"]
        fixed["_u_dot"] = -arr["Iu1"]
        fixed["_I0"] = arr["I0"]
        fixed["_u"] = arr["Iu"]
        starts_ = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        flat_samples = np.concatenate(sample) if sample else np.zeros(0, np.int64)
        flat_wphi = np.concatenate(wphi) if wphi else np.zeros(0)
        return EquationBlock(arr["run"], arr["unit"], fixed, y, flat_samples.astype(np.int64),
                      flat_wphi, starts_, s)

    upper, lower = windows("upper"), windows("lower")

    # Break-away events: the last sample of each stick phase followed by slip.
    b_run, b_unit, b_dir, b_alpha, b_wu, b_ts, b_idx, b_u = [], [], [], [], [], [], [], []
    for k, r in enumerate(runs):
        for s0, s1 in intervals(r.rest_l):
            if s0 == 0 or s1 >= len(r.t) - 2 or s1 - s0 < 2:
                continue  # a stick from the run's start (unknown dwell) or to its end
            ib = s1 - 1
            moved = r.theta_l[s1:] - r.theta_l[ib]
            nz = np.flatnonzero(moved != 0)
            if nz.size == 0:
                continue
            b_run.append(k)
            b_unit.append(unit(k, r.t[ib] - r.t[0]))
            b_dir.append(float(np.sign(moved[nz[0]])))
            b_alpha.append(r.alpha[ib])
            b_wu.append(r.omega_u[ib])
            b_ts.append(r.t[ib] - r.t[s0])
            b_idx.append(first[k] + ib)
            b_u.append(r.u[ib])
    s = np.asarray(b_dir, float)
    w_u = np.asarray(b_wu, float)
    # The encoder sees the break-away a delay after it, while the string winds on at omega_u:
    # with the net torque growing at k_theta omega_u, the disc needs a delay ~ omega_u^(-1/3)
    # to move one count, so the torque read overshoots by ~ omega_u^(2/3); the omega_u term
    # takes string damping at rest and what the Stribeck drop changes.
    fixed_b = {"k_theta": s * np.asarray(b_alpha, float),
               "nu": -s * w_u, "nu_delay": -s * np.abs(w_u) ** (2.0 / 3.0),
               "T_static+": (s > 0).astype(float), "T_static-": (s < 0).astype(float),
               "_u": s * np.asarray(b_u, float)}
    breakaway = EquationBlock(np.asarray(b_run, np.int64), np.asarray(b_unit, np.int64), fixed_b,
                       np.zeros(len(s)), direction=s)
    return Observations(
        condition.id, runs, [r.purpose for r in condition.runs], float(k_m), t, run_of,
        cat["omega_l"], cat["omega_u"], cat["theta_l"], alpha, cat["u"], dt, first, upper,
        lower, breakaway, np.asarray(b_ts, float), np.asarray(b_idx, np.int64),
    )
