"""One condition's experiment: the table of its runs, the summary (the vibration-free
boundary and the co-existence interval), and the result files (:mod:`stickslip.experiment`,
step 9)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..logs import Condition
from ..results import EXPERIMENT_COLUMNS, REGIMES, STARTS, VIBRATING
from ..signals import angle_step
from .run import MeasuredSteadyState, analyse_run
from .settings import ExperimentSettings

#: ``u_c`` values are grouped after rounding to this many decimals (1 uV).
U_DIGITS = 6


@dataclass(frozen=True, slots=True, eq=False)
class ConditionExperiment:
    """The experiment of one condition: its runs' analyses, their table and the summary."""

    condition: str
    states: tuple[MeasuredSteadyState, ...]
    table: pd.DataFrame
    summary: dict[str, Any]


def experiment_table(states: Sequence[MeasuredSteadyState]) -> pd.DataFrame:
    """The rows of ``experiment.csv`` (:data:`stickslip.results.EXPERIMENT_COLUMNS`), sorted
    by ``u_c``, start and order."""
    table = pd.DataFrame([st.row() for st in states], columns=list(EXPERIMENT_COLUMNS))
    if table.empty:
        return table
    rank = table["start"].map({name: i for i, name in enumerate(STARTS)}).fillna(len(STARTS))
    table = table.assign(_rank=rank).sort_values(["u_c", "_rank", "order"], kind="stable")
    return table.drop(columns="_rank").reset_index(drop=True)


def read_table(path: str | Path) -> pd.DataFrame:
    """Read an ``experiment.csv`` back (empty regimes as ``""``, ``settled`` as bool)."""
    table = pd.read_csv(path, keep_default_na=True)
    for column in ("regime", "settle_reason", "run", "start"):
        table[column] = table[column].fillna("").astype(str)
    for column in ("settled", "extrapolated"):  # a table written before 'extrapolated': False
        values = table[column] if column in table else pd.Series(False, index=table.index)
        table[column] = values.astype(str).str.lower().isin(("true", "1"))
    return table


def extrapolated_mask(table: pd.DataFrame) -> pd.Series:
    """Which rows are extrapolated (all False for a table without the column)."""
    if "extrapolated" not in table:
        return pd.Series(False, index=table.index)
    return table["extrapolated"].astype(str).str.lower().isin(("true", "1"))


def _evidence(table: pd.DataFrame, voltage: pd.Series, voltages: Sequence[float | None]
              ) -> dict[str, int]:
    """How many settled runs at ``voltages`` a result rests on, and how many are extrapolated."""
    rows = voltage.isin([u for u in voltages if u is not None]) & table["settled"].astype(bool)
    return {"runs": int(rows.sum()),
            "extrapolated_runs": int((rows & extrapolated_mask(table)).sum())}


def voltage_grid(table: pd.DataFrame) -> list[float]:
    return sorted({round(float(u), U_DIGITS) for u in table["u_c"]})


def _bracket(low: float | None, high: float | None) -> float | None:
    return None if low is None or high is None else round(high - low, U_DIGITS)


def summarise(table: pd.DataFrame, condition: str = "") -> dict[str, Any]:
    """The condition's derived quantities (procedure, step 9), from its table.

    Returns a JSON-ready dict: the ``u_c`` grid, the regimes per voltage and start, the runs that
    did not settle, ``no_vibration_above`` and ``coexistence`` (each with ``value``, ``unit``,
    brackets, ``resolution`` and ``absent_reason`` when absent, and ``runs`` /
    ``extrapolated_runs``: the settled runs at the voltages each rests on and how many of them are
    extrapolated from a decaying oscillation), and the voltage range of each regime.
    """
    grid = voltage_grid(table)
    voltage = table["u_c"].map(lambda u: round(float(u), U_DIGITS))
    by_voltage = []
    vibrating: list[float] = []
    quiet: list[float] = []  # every run settled at constant velocity
    agree: list[float] = []  # every start determined, one regime
    coexist: list[float] = []
    for u in grid:
        rows = table[voltage == u]
        done = rows[rows["settled"]]
        regimes = {start: sorted(set(done.loc[done["start"] == start, "regime"]))
                   for start in STARTS if (rows["start"] == start).any()}
        seen = set(done["regime"])
        if seen & set(VIBRATING):
            vibrating.append(u)
        if len(done) == len(rows) and not seen & set(VIBRATING):
            quiet.append(u)
        if len(seen) > 1:
            coexist.append(u)
        elif len(done) == len(rows) and len(seen) == 1:
            agree.append(u)
        by_voltage.append({
            "u_c": u, "regimes": regimes, "coexistence": len(seen) > 1,
            "unsettled": sorted(rows.loc[~rows["settled"], "run"]),
        })

    no_vib: dict[str, Any] = {
        "unit": "V", "description": "input voltage above which no torsional vibration is seen "
        "in steady state (cf. 3.8 V in Section 5.1): every run at and above 'value' settled at "
        "constant velocity; the boundary lies in (lower_bound, upper_bound]",
    }
    if not vibrating:
        no_vib.update(value=None, lower_bound=None, upper_bound=None, resolution=None,
                      absent_reason="no settled run vibrates (stick-slip or cycle) at any u_c "
                      f"in [{grid[0]:g}, {grid[-1]:g}] V" if grid else "no steady-state runs")
    else:
        low = max(vibrating)
        above = [u for u in grid if u > low]
        high = None
        for i, u in enumerate(above):
            if all(v in quiet for v in above[i:]):
                high = u
                break
        if high is None:
            why = (f"vibration is seen up to the highest u_c measured ({low:g} V)" if not above
                   else f"not every run above {low:g} V settled at constant velocity")
            no_vib.update(value=None, lower_bound=low, upper_bound=None, resolution=None,
                          absent_reason=why + ": the boundary lies above")
        else:
            no_vib.update(value=high, lower_bound=low, upper_bound=high,
                          resolution=_bracket(low, high))
        no_vib.update(_evidence(table, voltage, [low] + [u for u in grid if high is not None
                                                         and u >= high]))

    coex: dict[str, Any] = {
        "unit": "V", "description": "input voltages at which settled runs reach different "
        "regimes (from rest and spun up: a stable equilibrium and a stable limit cycle "
        "co-exist); value = [lowest, highest] voltage observed, edges bracketed by the "
        "neighbouring voltages at which all runs settled and agree",
        "voltages": coexist,
    }
    spacing = max(np.diff(grid), default=None) if len(grid) > 1 else None
    if not coexist:
        coex.update(value=None, lower_edge=None, upper_edge=None,
                    resolution=None if spacing is None else round(float(spacing), U_DIGITS),
                    absent_reason="at no voltage of the grid do the settled runs reach different "
                    "regimes; an interval narrower than the grid spacing could lie between its "
                    "voltages")
    else:
        lo, hi = coexist[0], coexist[-1]
        below = [u for u in agree if u < lo]
        beyond = [u for u in agree if u > hi]
        lower_edge = [max(below) if below else None, lo]
        upper_edge = [hi, min(beyond) if beyond else None]
        widths = [_bracket(*lower_edge), _bracket(*upper_edge)]
        coex.update(value=[lo, hi], lower_edge=lower_edge, upper_edge=upper_edge,
                    resolution=None if None in widths else max(widths))
        coex.update(_evidence(table, voltage, [lower_edge[0], *coexist, upper_edge[1]]))
        gaps = [u for u in agree if lo < u < hi]
        if gaps:
            coex["note"] = (f"not contiguous: the runs agree at {', '.join(f'{u:g}' for u in gaps)}"
                            " V inside the interval")

    ranges = {}
    for regime in REGIMES:
        us = sorted(set(voltage[table["regime"] == regime]))
        if us:
            ranges[regime] = [us[0], us[-1]]
    unsettled = table[~table["settled"]]
    return {
        "condition": condition,
        "units": {"u_c": "V", "omega": "rad/s", "period": "s"},
        "u_c_grid": grid,
        "runs": int(len(table)),
        "settled_runs": int(table["settled"].sum()),
        "extrapolated_runs": int(extrapolated_mask(table).sum()),
        "unsettled": [{"run": r.run, "u_c": float(r.u_c), "start": r.start,
                       "reason": r.settle_reason} for r in unsettled.itertuples()],
        "regime_ranges": ranges,
        "no_vibration_above": no_vib,
        "coexistence": coex,
        "by_voltage": by_voltage,
    }


def analyse_condition(condition: Condition, settings: ExperimentSettings | None = None
                      ) -> ConditionExperiment:
    """:func:`analyse_run` on every ``steady_state`` run of a condition, its table and summary.

    The encoder steps are estimated once from all runs of the condition (one set-up, one pair of
    encoders), so that a run in which a disc never moves still gets its resolution.
    """
    runs = condition.runs
    steps = (angle_step([r.theta_l for r in runs]), angle_step([r.theta_u for r in runs]))
    states = tuple(analyse_run(run, settings, angle_steps=steps)
                   for run in condition.steady_state_runs)
    table = experiment_table(states)
    return ConditionExperiment(condition.id, states, table, summarise(table, condition.id))


def choose_timeseries(table: pd.DataFrame, summary: Mapping[str, Any], count: int = 4
                      ) -> list[float]:
    """Up to ``count`` voltages whose runs Fig. 13 shows (:func:`timeseries_table`): the
    co-existence voltages first, then the lowest and highest vibrating voltage, the first
    vibration-free one above, and the lowest voltage; in increasing order."""
    grid = voltage_grid(table)
    if not grid:
        return []
    picks: list[float] = []

    def add(u: float | None) -> None:
        if u is not None and u not in picks and len(picks) < count:
            picks.append(round(float(u), U_DIGITS))

    for u in summary.get("coexistence", {}).get("voltages", [])[:2]:
        add(u)
    vib = sorted({round(float(u), U_DIGITS)
                  for u in table.loc[table["regime"].isin(VIBRATING), "u_c"]})
    if vib:
        add(vib[0])
        add(vib[len(vib) // 2])
        add(vib[-1])
    add(summary.get("no_vibration_above", {}).get("value"))
    for u in (grid[0], grid[len(grid) // 2], grid[-1]):
        add(u)
    return sorted(picks)


#: Columns of ``experiment_timeseries.csv``: name -> (unit, meaning).
TIMESERIES_COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "u_c": ("V", "a voltage the figure shows (timeseries_u_c, or chosen by choose_timeseries)"),
    "start": ("", "rest or spun_up"),
    "run": ("", "the run shown at that voltage and start (its row of experiment.csv); empty "
            "when there is none, or its record was too short to analyse"),
    "t": ("s", "log time of a sample of the analysed part (after the last change of u)"),
    "omega_l": ("rad/s", "the estimated lower-disc velocity there"),
    "rest_l": ("-", "1 where the lower disc is at rest, else 0"),
}
TIMESERIES_COLUMNS: tuple[str, ...] = tuple(TIMESERIES_COLUMN_DOCS)


def timeseries_table(result: ConditionExperiment, voltages: Sequence[float]) -> pd.DataFrame:
    """The traces Fig. 13 shows (``experiment_timeseries.csv``, :data:`TIMESERIES_COLUMNS`):
    per voltage and start (:data:`stickslip.results.STARTS`) the analysed part of the last run
    recorded there, one row per sample; a voltage and start without a run (or whose first run
    there was too short to analyse) one row with an empty ``run``."""
    parts = []
    for u in voltages:
        for start in STARTS:
            match = [st for st in result.states if st.start == start
                     and round(st.u_c, U_DIGITS) == round(float(u), U_DIGITS)]
            key = {"u_c": float(u), "start": start}
            if not match or match[0].t.size == 0 or match[-1].t.size == 0:
                parts.append(pd.DataFrame([{**key, "run": "", "t": np.nan, "omega_l": np.nan,
                                            "rest_l": np.nan}]))
                continue
            st = match[-1]
            parts.append(pd.DataFrame({**key, "run": st.run, "t": st.t, "omega_l": st.omega_l,
                                       "rest_l": st.rest_l.astype(np.int8)}))
    if not parts:
        return pd.DataFrame(columns=list(TIMESERIES_COLUMNS))
    return pd.concat(parts, ignore_index=True)[list(TIMESERIES_COLUMNS)]


def read_timeseries(path: str | Path) -> pd.DataFrame:
    """Read an ``experiment_timeseries.csv`` back (``run`` as text, ``rest_l`` as bool)."""
    table = pd.read_csv(path, keep_default_na=True)
    table["run"] = table["run"].fillna("").astype(str)
    table["start"] = table["start"].fillna("").astype(str)
    table["rest_l"] = table["rest_l"].fillna(0).astype(bool)
    return table


def write_outputs(result: ConditionExperiment, table: str | Path, summary: str | Path,
                  timeseries: str | Path, timeseries_u_c: Sequence[float] = (),
                  timeseries_count: int = 4) -> None:
    """Write a condition's ``experiment.csv``, ``experiment_summary.json`` and
    ``experiment_timeseries.csv``: the traces of the runs at ``timeseries_u_c`` [V] or, if
    empty, at the ``timeseries_count`` voltages of :func:`choose_timeseries`."""
    Path(table).parent.mkdir(parents=True, exist_ok=True)
    result.table.to_csv(table, index=False, float_format="%.6g")
    Path(summary).write_text(json.dumps(result.summary, indent=1, allow_nan=False) + "\n")
    voltages = list(timeseries_u_c) or choose_timeseries(result.table, result.summary,
                                                         timeseries_count)
    timeseries_table(result, voltages).to_csv(timeseries, index=False, float_format="%.6g")
