"""What the discrepancy figures show, as result files: the evidence of one condition's verdict
per equation and where the unexplained lives (``discrepancy_evidence.csv``), and the measured
and simulated time series of a few steady-state runs (``discrepancy_timeseries.csv``). The
figures are drawn from them by :mod:`stickslip.report.discrepancy` (rule
``plot_discrepancy``); nothing here draws.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..effects import REGISTRY, PositionFriction
from ..experiment import analyse_run
from ..logs import Condition
from ..results import VIBRATING
from .fitting import Fit, Fitter
from .localization import Location, classify_phases
from .observations import BLOCKS

if TYPE_CHECKING:
    from .condition import ConditionDiscrepancy

FloatArray = npt.NDArray[np.float64]

#: Columns of ``discrepancy_evidence.csv``: name -> (unit, meaning). One row per equation of
#: the lower and the upper disc (a slip window) and per break-away; then, when the generic terms
#: find structure (:mod:`stickslip.discrepancy.localization`), rows of block ``location``: per
#: block (``aspect`` equation), per block and phase (phase), per block and signal (signal). A
#: column that does not apply to a row is empty.
EVIDENCE_COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "block": ("", "the block of equations: upper, lower (slip windows) or breakaway; or "
              "location (a row of where the unexplained lives)"),
    "evidence_for": ("", "the candidate whose prediction is shown: the first named cause, else "
                     "the candidate of the largest held-out gain against the nominal model"),
    "omega_l": ("rad/s", "lower window: phi-weighted mean lower-disc velocity"),
    "omega_l_dot": ("rad/s^2", "lower window: phi-weighted mean lower-disc acceleration"),
    "friction_torque": ("N m", "lower window: the friction torque the nominal fit's inertia "
                        "and stiffness read from the motion, -(J_A omega_l_dot + k_theta "
                        "alpha) (phi-weighted mean)"),
    "theta_l": ("rad", "lower window: lower-disc angle at its middle sample, mod 2 pi; where "
                "position friction was fitted with a phase per run, shifted by the run's fitted "
                "phase so that every run's ripple lines up"),
    "t": ("s", "lower window: time of its middle sample on the condition's clock"),
    "alpha_dot": ("rad/s", "window: phi-weighted mean string twist rate"),
    "residual": ("N m", "window: the nominal model's residual torque (phi-weighted mean)"),
    "stick_time": ("s", "break-away: the preceding stick time t_s"),
    "breakaway_torque": ("N m", "break-away: the measured torque -s k_theta alpha - nu s "
                         "omega_u of the nominal fit"),
    "nominal": ("N m", "break-away: as the nominal model predicts it"),
    "candidate": ("N m", "break-away: as the nominal model with evidence_for predicts it"),
    "phase": ("", "equation: the phase of the cycle it lies in (voltage_step, reversal, "
              "breakaway, approach_to_stick, stick, slip); location (aspect phase): the phase"),
    "aspect": ("", "location: what the row locates by: equation, phase or signal"),
    "of_block": ("", "location: the block the row describes"),
    "signal": ("", "location (aspect signal): the measured signal (localization.SIGNALS)"),
    "equations": ("", "location (equation, phase): number of equations"),
    "row_share": ("-", "location (equation, phase): share of the equations (of all; of the "
                  "block's)"),
    "improvement_share": ("-", "location (equation, phase): share of the drop of the squared "
                          "residuals, base to generic model, in-sample (of all; of the "
                          "block's)"),
    "rms_ratio": ("-", "location (phase): the base model's residual RMS in the phase over the "
                  "block's"),
    "held_out_gain": ("-", "location (equation): the generic terms' held-out gain in the block "
                      "(median over test units)"),
    "partial_r2": ("-", "location (signal): the share of the base model's residual sum of "
                   "squares in the block that the signal's column removes (empty: already a "
                   "column of the model, or the block's scale)"),
}
EVIDENCE_COLUMNS: tuple[str, ...] = tuple(EVIDENCE_COLUMN_DOCS)

#: Columns of ``discrepancy_timeseries.csv``: name -> (unit, meaning).
TIMESERIES_COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "run": ("", "a vibrating steady-state run from rest (low, middle and high u_c)"),
    "u_c": ("V", "its voltage"),
    "source": ("", "measured, identified model (before) or extended model (after)"),
    "t": ("s", "time in the run (the last 20 s)"),
    "omega_l": ("rad/s", "lower-disc velocity"),
}
TIMESERIES_COLUMNS: tuple[str, ...] = tuple(TIMESERIES_COLUMN_DOCS)
#: The sources of ``discrepancy_timeseries.csv``, in the order they are drawn.
TIMESERIES_SOURCES: tuple[str, ...] = ("measured", "identified model", "extended model")
#: The length of the end of each run that the time series keep [s].
TIMESERIES_TAIL_S = 20.0


def window_torque(fitter: Fitter, fit: Fit, block: str) -> tuple[FloatArray, FloatArray]:
    """Per window of ``block``: the residual torque (N m, phi-weighted mean) of ``fit``, and
    the window's phi-weight ``I0``."""
    blk = getattr(fitter.obs, block)
    I0 = blk.fixed["_I0"]
    return fit.residuals[block] / fitter.weights[block] / I0, I0


def _angle_offsets(fit: Fit, row_run: npt.NDArray[np.int64]) -> FloatArray:
    """Per row, the angle that lines up the run's position ripple when ``fit`` has one with a
    phase per run (:meth:`stickslip.effects.PositionFriction.angle_offsets`), else 0."""
    effect = REGISTRY["position_friction"]
    assert isinstance(effect, PositionFriction)
    offsets = effect.angle_offsets(fit) if effect.name in fit.model.per_run else {}
    return np.array([offsets.get(int(k), 0.0) for k in row_run])


def evidence_table(result: ConditionDiscrepancy) -> pd.DataFrame:
    """The evidence for the verdict of a :class:`~stickslip.discrepancy.ConditionDiscrepancy`
    (:data:`EVIDENCE_COLUMN_DOCS`): the nominal model's residuals per window, what they are
    plotted against, and the break-away torques as measured, as the nominal model and as the
    named (or strongest) candidate predict them."""
    d = result.diagnosis
    f, obs = d.fitter, d.fitter.obs
    first = d.first_round
    name = d.causes[0] if d.causes else max(first, key=lambda t: t.gain).candidate
    cand = next(t for t in first if t.candidate == name).fit
    v = f.values(d.nominal)
    lo, up, bk = obs.lower, obs.upper, obs.breakaway
    I0 = lo.fixed["_I0"]
    mid = lo.sample[lo.starts + np.diff(np.append(lo.starts, lo.sample.size)) // 2]
    r_lo, _ = window_torque(f, d.nominal, "lower")
    r_up, _ = window_torque(f, d.nominal, "upper")
    lower = pd.DataFrame({
        "block": "lower", "omega_l": lo.fixed["b_l"] / I0, "omega_l_dot": lo.fixed["J_A"] / I0,
        "friction_torque": -(v["J_A"] * lo.fixed["J_A"] + v["k_theta"] * lo.fixed["k_theta"])
        / I0,
        "theta_l": np.mod(obs.theta_l[mid] + _angle_offsets(cand, lo.run), 2 * np.pi),
        "t": obs.t[mid],
        "alpha_dot": lo.fixed["_alpha_dot"] / I0, "residual": r_lo})
    upper = pd.DataFrame({"block": "upper", "alpha_dot": up.fixed["_alpha_dot"] / up.fixed["_I0"],
                          "residual": r_up})
    parts = [upper, lower]
    if bk.size:
        T_b = -bk.fixed["k_theta"] * v["k_theta"] - bk.fixed["nu"] * v["nu"]
        w = f.weights["breakaway"]
        parts.append(pd.DataFrame({
            "block": "breakaway", "stick_time": obs.stick_time, "breakaway_torque": T_b,
            "nominal": T_b + d.nominal.residuals["breakaway"] / w,
            "candidate": T_b + (cand.residuals["breakaway"]
                                - d.reference.residuals["breakaway"]) / w}))
    phases = (result.location.row_phases if result.location is not None
              and result.location.row_phases else classify_phases(obs, d.settings.window_s))
    for part in parts:
        part["phase"] = phases[str(part["block"].iloc[0])] if len(part) else []
    if result.location is not None:
        parts.append(location_table(result.location))
    table = pd.concat([p for p in parts if len(p)], ignore_index=True)
    table["evidence_for"] = name
    return table.reindex(columns=list(EVIDENCE_COLUMNS))


def location_table(location: Location) -> pd.DataFrame:
    """The ``location`` rows of ``discrepancy_evidence.csv`` (:data:`EVIDENCE_COLUMN_DOCS`),
    none when the location has no numbers (nothing to locate)."""
    rows: list[dict[str, object]] = []
    total = sum(e["equations"] for e in location.blocks.values())
    for b in BLOCKS:
        e = location.blocks.get(b)
        if e is None:
            continue
        rows.append({"aspect": "equation", "of_block": b, "equations": e["equations"],
                     "row_share": e["equations"] / total if total else None,
                     "improvement_share": e["improvement_share"],
                     "held_out_gain": e["held_out_gain"]})
        for p, f in location.phases.get(b, {}).items():
            rows.append({"aspect": "phase", "of_block": b, "phase": p,
                         "equations": f["equations"], "row_share": f["row_share"],
                         "improvement_share": f["improvement_share"],
                         "rms_ratio": f["rms_ratio"]})
        for sig, r2 in location.signals.get(b, {}).items():
            rows.append({"aspect": "signal", "of_block": b, "signal": sig, "partial_r2": r2})
    table = pd.DataFrame(rows)
    table.insert(0, "block", "location")
    return table


def timeseries_table(result: ConditionDiscrepancy, condition: Condition, count: int = 3
                     ) -> pd.DataFrame:
    """Measured lower-disc velocity of ``count`` vibrating steady-state runs from rest (low,
    middle, high ``u_c``) and the identified (before) and extended (after) models' simulations
    of the same logged voltage, the last :data:`TIMESERIES_TAIL_S` of each
    (:data:`TIMESERIES_COLUMN_DOCS`)."""
    simulated = {key: {st.run: st for st in result.simulated[key].states}
                 for key in ("before", "after") if key in result.simulated}
    runs = [r for r in condition.steady_state_runs if r.start == "rest"]
    measured = [analyse_run(r) for r in runs]
    vib = [m for m in measured if m.regime in VIBRATING] or measured
    pick = [vib[int(i)] for i in np.unique(np.linspace(0, len(vib) - 1, min(count, len(vib)))
                                            .round())] if vib else []
    parts = []
    for m in pick:
        for source, st in zip(TIMESERIES_SOURCES, (m, simulated.get("before", {}).get(m.run),
                                                   simulated.get("after", {}).get(m.run)),
                              strict=True):
            if st is None or st.t.size == 0:
                continue
            keep = st.t >= st.t[-1] - TIMESERIES_TAIL_S
            parts.append(pd.DataFrame({"run": m.run, "u_c": m.u_c, "source": source,
                                       "t": st.t[keep], "omega_l": st.omega_l[keep]}))
    if not parts:
        return pd.DataFrame(columns=list(TIMESERIES_COLUMNS))
    return pd.concat(parts, ignore_index=True)[list(TIMESERIES_COLUMNS)]


def write_figure_data(result: ConditionDiscrepancy, condition: Condition, evidence: str | Path,
                      timeseries: str | Path) -> None:
    """``discrepancy_evidence.csv`` (:func:`evidence_table`) and ``discrepancy_timeseries.csv``
    (:func:`timeseries_table`)."""
    evidence_table(result).to_csv(evidence, index=False, float_format="%.9g")
    timeseries_table(result, condition).to_csv(timeseries, index=False, float_format="%.6g")


def read_evidence(path: str | Path) -> pd.DataFrame:
    """Read a ``discrepancy_evidence.csv`` back."""
    return pd.read_csv(path, keep_default_na=True)


def read_timeseries(path: str | Path) -> pd.DataFrame:
    """Read a ``discrepancy_timeseries.csv`` back (``run`` as text)."""
    table = pd.read_csv(path, keep_default_na=True)
    table["run"] = table["run"].fillna("").astype(str)
    return table

