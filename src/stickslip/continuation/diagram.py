"""The bifurcation diagram of one parameter set (Fig. 9): equilibria, Hopf points, the periodic
branches, the labelled points A-E, and its files ``continuation.csv`` and ``points.json``.

The diagram (Fig. 9)
--------------------
- ``e1``: the equilibrium set (8)-(9) for ``u_c <= u_E``; it shrinks to a point at **A**
  (``u_c = u_E``, eq. 7), where the branch of isolated equilibria (6) starts.
- ``e2, e3, e4``: the isolated equilibria, split where their stability (eigenvalues of the
  linearisation, :func:`stickslip.thresholds.jacobian`) changes: at the Hopf points **B** and
  **C**, found here as the zeros of the largest real part of the eigenvalues (independently of
  the criterion (10)-(11) that gives ``u_h1, u_h2`` in :mod:`stickslip.thresholds`).
- ``p1, p2, ...``: branches of periodic orbits, each of one kind: *slip* orbits (the lower disc
  never stops, born at a Hopf point) or *stick-slip* orbits (a stick phase per period)
  (:mod:`stickslip.continuation.branches`). They meet at **grazing** orbits, which touch
  ``omega_l = 0`` with zero stick time. **D** and **E** are the lowest and the highest turning
  point in ``u_c`` of the periodic branches.

Outputs
-------
:func:`bifurcation_diagram` returns a :class:`Diagram`: ``table`` (the rows of
``continuation.csv``, columns :data:`stickslip.results.DIAGRAM_COLUMNS`, units in
:data:`~stickslip.results.DIAGRAM_UNITS` and :data:`~stickslip.results.DIAGRAM_EXTRA_UNITS`)
and ``points`` (A-E, plus the grazing orbits and every turning point; ``points.json``).
:meth:`Diagram.write` writes both files, :func:`load_diagram` reads them back (what the report,
:mod:`stickslip.report.continuation`, draws from).

Cost
----
The nominal diagram (about 650 orbits at ``u_step = 0.01 V``) takes about 3000 map
evaluations, each one period of the compiled event-driven flow: about a second
(``benchmarks/bench_continuation.py``, which also times a brute-force sweep).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from ..model import Parameters, parameter_set
from ..results import (
    DIAGRAM_COLUMNS,
    KIND_EQUILIBRIUM,
    KIND_EQUILIBRIUM_SET,
    KIND_PERIODIC,
    ORBIT_STICK_SLIP,
    to_jsonable,
)
from ..thresholds import compute_thresholds, equilibrium_branch, jacobian, voltage_at
from .branches import periodic_branches, turning_points
from .following import BranchPoint, Segment, max_abs_multiplier
from .maps import FloatArray, Shooting, followed_states
from .settings import ContinuationSettings
from .variants import friction_variant

log = logging.getLogger(__name__)

#: Units of the quantities of ``points.json``.
POINT_UNITS = {"u_c": "V", "omega_l": "rad/s", "omega_max": "rad/s", "omega_min": "rad/s",
               "period": "s", "frequency": "rad/s"}


# ---------------------------------------------------------------------------------------------
# Equilibria and Hopf points
# ---------------------------------------------------------------------------------------------
def _max_real(params: Parameters, omega: float) -> float:
    """The largest real part of the eigenvalues of eq. (1) linearised at ``omega`` [1/s]."""
    return float(np.max(np.linalg.eigvals(jacobian(params, omega)).real))


def hopf_points(params: Parameters, omega_max: float) -> list[tuple[float, float, float]]:
    """Hopf points of the isolated equilibria with ``0 < omega_eq <= omega_max``:
    ``(u_c [V], omega_eq [rad/s], frequency [rad/s])``, where the largest real part of the
    eigenvalues of the linearisation changes sign (a complex pair crossing the imaginary
    axis), by ascending ``omega_eq``."""
    grid = np.unique(np.concatenate([np.geomspace(1e-6, omega_max, 1500),
                                     np.linspace(1e-3, omega_max, 1500)]))
    vals = np.array([_max_real(params, w) for w in grid])
    out = []
    for i in np.flatnonzero(np.sign(vals[1:]) != np.sign(vals[:-1])):
        w = brentq(lambda x: _max_real(params, x), grid[i], grid[i + 1], xtol=1e-15,
                   rtol=4 * np.finfo(float).eps)
        ev = np.linalg.eigvals(jacobian(params, w))
        freq = float(np.max(np.abs(ev.imag)))
        if freq > 0:
            out.append((float(voltage_at(params, w)), float(w), freq))
    return out


def _loses_stability(params: Parameters, omega_h: float) -> bool:
    """Whether the isolated equilibria are stable just below the Hopf velocity and unstable
    just above it."""
    d = 1e-6 * max(omega_h, 1e-3)
    return _max_real(params, omega_h - d) < 0.0 < _max_real(params, omega_h + d)


# ---------------------------------------------------------------------------------------------
# The rows of continuation.csv
# ---------------------------------------------------------------------------------------------
def _u_grid(s: ContinuationSettings) -> FloatArray:
    n = int(math.floor((s.u_max - s.u_min) / s.u_step + 1e-9))
    return np.round(s.u_min + s.u_step * np.arange(n + 1), 12)


def _row(branch: str, kind: str, u: float, omega_max: float, omega_min: float, *,
         omega_eq: float = math.nan, period: float = math.nan, stable: bool,
         max_abs_multiplier: float = math.nan, stick_fraction: float = math.nan,
         max_real_eigenvalue: float = math.nan, orbit: str = "", mark: str = "") -> dict:
    return {"branch": branch, "kind": kind, "u_c": float(u), "omega_max": float(omega_max),
            "omega_min": float(omega_min), "omega_eq": float(omega_eq), "period": float(period),
            "stable": bool(stable), "max_abs_multiplier": float(max_abs_multiplier),
            "stick_fraction": float(stick_fraction),
            "max_real_eigenvalue": float(max_real_eigenvalue), "orbit": orbit, "label": mark,
            "section_omega_u": math.nan, "section_omega_l": math.nan}


def _equilibrium_rows(params: Parameters, s: ContinuationSettings, u_E: float,
                      hopfs: list[tuple[float, float, float]], set_stable: Callable[[float], bool]
                      ) -> list[dict]:
    """The rows of the equilibrium set (e1, on the grid up to A) and of the isolated
    equilibria (e2, e3, ...: on the grid above A, split at the Hopf points)."""
    grid = _u_grid(s)
    rows = []
    # e1: the equilibrium set, omega = 0 (eqs. 8-9), up to A.
    for u in [*grid[grid < u_E], u_E] if s.u_min <= u_E else grid[grid < u_E]:
        if u > s.u_max:
            break
        rows.append(_row("e1", KIND_EQUILIBRIUM_SET, u, 0.0, 0.0, omega_eq=0.0,
                         stable=set_stable(u), mark="A" if u == u_E else ""))
    # Isolated equilibria (eq. 6), split where their stability changes.
    df = equilibrium_branch(params, grid[grid > u_E])
    iso = []
    if s.u_min <= u_E <= s.u_max:
        mr = _max_real(params, 1e-9 * max(1.0, params.omega_sl))
        iso.append({"u": u_E, "omega": 0.0, "root": 0, "max_real": mr, "label": "A"})
    for r in df.itertuples():
        iso.append({"u": r.u_c, "omega": r.omega_eq, "root": r.root,
                    "max_real": r.max_real_eigenvalue, "label": ""})
    number = 2
    for root in sorted({r["root"] for r in iso}):
        seq = sorted((r for r in iso if r["root"] == root), key=lambda r: r["u"])
        segment: list[dict] = []
        for r in seq:
            stable = r["max_real"] < 0.0
            if segment and (segment[-1]["max_real"] < 0.0) != stable:
                # A Hopf point between the two rows ends this segment and starts the next.
                lo, hi = segment[-1]["u"], r["u"]
                inside = [(h, w) for (h, w, _) in hopfs if lo < h < hi]
                joint = None
                if inside:
                    h, w = inside[0]
                    joint = {"u": h, "omega": w, "root": root, "max_real": 0.0, "label": ""}
                    segment.append({**joint, "max_real": -0.0 if not stable else 0.0})
                rows += _iso_rows(segment, f"e{number}")
                number += 1
                segment = [joint] if joint else []
            segment.append(r)
        if segment:
            rows += _iso_rows(segment, f"e{number}")
            number += 1
    return rows


def _iso_rows(segment: list[dict], name: str) -> list[dict]:
    # The segment's stability is that of its interior (a Hopf end point is marginal).
    inner = [r for r in segment if r["max_real"] != 0.0] or segment
    stable = bool(np.median([r["max_real"] for r in inner]) < 0.0)
    return [_row(name, KIND_EQUILIBRIUM, r["u"], r["omega"], r["omega"], omega_eq=r["omega"],
                 stable=stable, max_real_eigenvalue=r["max_real"], mark=r["label"])
            for r in segment]


def _orbit_row(name: str, kind: str, p: BranchPoint, mark: str = "",
               state_names: tuple[str, ...] = ()) -> dict:
    r = p.ret
    mult = max((abs(m) for m in p.multipliers), default=math.nan)
    period = r.period
    row = _row(name, KIND_PERIODIC, p.y[-1], r.omega_l[1], max(r.omega_l[0], 0.0),
               period=period, stable=bool(mult < 1.0), max_abs_multiplier=mult,
               stick_fraction=0.0 if p.hopf else r.stick_time / period, orbit=kind,
               mark=mark)
    row["section_omega_u"] = float(p.y[0])
    row["section_omega_l"] = 0.0 if kind == ORBIT_STICK_SLIP else max(float(p.y[1]), 0.0)
    # The friction states on the section (before u_c, the last unknown).
    z = p.y[-1 - len(state_names):-1]
    row.update({f"section_{n}": float(v) for n, v in zip(state_names, z, strict=True)})
    return row


def _periodic_rows(paths: list[list[Segment]], state_names: tuple[str, ...] = ()
                   ) -> tuple[list[dict], dict[str, dict[str, Any]]]:
    """Name the segments p1, p2, ... in the order followed; their rows and their entries of
    ``points.json``'s ``branches``."""
    rows: list[dict] = []
    branches: dict[str, dict[str, Any]] = {}
    number = 1
    for path in paths:
        for seg in path:
            seg.name = f"p{number}"
            number += 1
            for pt in seg.points:
                rows.append(_orbit_row(seg.name, seg.kind, pt,
                                       "grazing" if pt.grazing else ("hopf" if pt.hopf else ""),
                                       state_names))
            us = [pt.y[-1] for pt in seg.points]
            branches[seg.name] = {"kind": KIND_PERIODIC, "orbit": seg.kind, "start": seg.start,
                                  "end": seg.end, "points": len(seg.points),
                                  "u_c_range": [min(us), max(us)]}
    return rows, branches


def _branch_at(table: pd.DataFrame, u: float) -> str:
    eq = table[(table.kind == KIND_EQUILIBRIUM) & np.isclose(table.u_c, u, atol=1e-12)]
    return str(eq.branch.iloc[0]) if len(eq) else ""


# ---------------------------------------------------------------------------------------------
# The labelled points of points.json
# ---------------------------------------------------------------------------------------------
def _point_entry(u: float | None, omega: float | None, kind: str | None, description: str,
                 **extra: Any) -> dict[str, Any]:
    entry: dict[str, Any] = {"u_c": u, "omega_l": omega, "type": kind,
                             "description": description}
    entry.update(extra)
    return entry


def _absent(description: str, reason: str) -> dict[str, Any]:
    return _point_entry(None, None, None, description, absent_reason=reason)


def _point_A(table: pd.DataFrame, u_E: float, s: ContinuationSettings) -> dict[str, Any]:
    """A: the equilibrium set shrinks to a point (eq. 7, u_E)."""
    if s.u_min <= u_E <= s.u_max:
        return _point_entry(
            u_E, 0.0, "non-smooth bifurcation of equilibria",
            "the equilibrium set E (eqs. 8-9) shrinks to a point and continues as the branch "
            "of isolated equilibria (eq. 7: u_E)", branches=["e1", _branch_at(table, u_E)])
    return _absent("u_E, eq. (7)", f"u_E = {u_E:.6g} V lies outside the range")


def _criticality(paths: list[list[Segment]], u_h: float) -> str:
    """Sub- or supercritical: whether the orbits born at the Hopf point are unstable (and
    coexist with the stable equilibria) or stable; from their Floquet multipliers."""
    for path in paths:
        for seg in path:
            if seg.hopf_u != u_h or len(seg.points) < 2:
                continue
            near = seg.points[1] if seg.start == "hopf" else seg.points[-2]
            unstable = max_abs_multiplier(near) > 1.0
            return "subcritical Hopf" if unstable else "supercritical Hopf"
    return "Hopf"


def _hopf_entries(paths: list[list[Segment]], hopfs: list[tuple[float, float, float]]
                  ) -> list[dict[str, Any]]:
    """Every Hopf point with its criticality."""
    return [_point_entry(u_h, omega_h, _criticality(paths, u_h), "Hopf bifurcation of the "
                         "isolated equilibria (a complex pair of eigenvalues crosses the "
                         "imaginary axis)", frequency=freq, period=2 * math.pi / freq)
            for u_h, omega_h, freq in hopfs]


def _points_B_C(params: Parameters, hopf_entries: list[dict[str, Any]],
                s: ContinuationSettings) -> tuple[dict[str, Any], dict[str, Any]]:
    """B: where the isolated equilibria lose stability as u_c grows (u_h1), C: where they
    regain it (u_h2); a Stribeck curve with negative damping from 0+ (Fig. 8a) has no B."""
    hopf_in = [h for h in hopf_entries if s.u_min <= h["u_c"] <= s.u_max]
    losing = [h for h in hopf_in if _loses_stability(params, h["omega_l"])]
    gaining = [h for h in hopf_in if not _loses_stability(params, h["omega_l"])]
    B = losing[0] if losing else _absent(
        "Hopf point where the equilibria lose stability (u_h1, eq. 16)",
        "no Hopf point where the isolated equilibria lose stability in the range")
    C = gaining[-1] if gaining else _absent(
        "Hopf point where the equilibria regain stability (u_h2, eq. 16)",
        "no Hopf point where the isolated equilibria regain stability in the range")
    return B, C


def _fold_entries(paths: list[list[Segment]]) -> list[dict[str, Any]]:
    """Every turning point in u_c of the periodic branches (named as in the table)."""
    entries = []
    for f in turning_points(paths):
        a, b = f["segments"]
        names = sorted({a.name, b.name})
        desc = ("the periodic branch turns at a grazing orbit (it touches omega_l = 0 with "
                "zero stick time); the Floquet multipliers jump across the unit circle"
                if f["grazing"] else "a Floquet multiplier passes through +1")
        if f["virtual"]:
            desc += (" -- on slip orbits held through omega_l = 0, where the disc would "
                     "stick: not an orbit of the system, neither D nor E")
        entries.append(_point_entry(f["u_c"], f["omega_max"], f["type"], desc,
                                    omega_max=f["omega_max"], omega_min=f["omega_min"],
                                    period=f["period"], turn=f["kind"], branches=names,
                                    virtual=f["virtual"]))
    return entries


def _points_D_E(fold_entries: list[dict[str, Any]], paths: list[list[Segment]],
                s: ContinuationSettings) -> tuple[dict[str, Any], dict[str, Any]]:
    """D: the lowest turning point where the branch turns back up (a minimum of u_c, where
    the orbits born at B meet the stick-slip orbits); E: the highest one turning back down --
    or, where a stable stick-slip branch that could not be followed on reaches further (none
    turns, or a law whose break-aways reset a friction state ends its stick-slip family at
    the grazing of its landing, where no slip family carries on), that branch's end: where
    the stable vibrations end as far as the continuation knows. Folds of virtual orbits are
    neither."""
    inside = [f for f in fold_entries if s.u_min < f["u_c"] < s.u_max and not f["virtual"]]
    lows = [f for f in inside if f["turn"] == "min"]
    highs = [f for f in inside if f["turn"] == "max"]
    D = min(lows, key=lambda f: f["u_c"]) if lows else _absent(
        "lowest fold of the periodic orbits (a minimum of u_c)",
        "the periodic branches have no turning point towards higher u_c in the range")
    E = max(highs, key=lambda f: f["u_c"]) if highs else _absent(
        "highest fold of the periodic orbits (a maximum of u_c)",
        "the periodic branches have no turning point towards lower u_c in the range")
    ends = [pnt for path in paths for seg in path if seg.kind == ORBIT_STICK_SLIP
            for pnt, why in ((seg.points[-1], seg.end), (seg.points[0], seg.start_reason))
            if why in ("failed", "stalled") and max_abs_multiplier(pnt) < 1.0]
    def end_entry(q: BranchPoint) -> dict[str, Any]:
        return _point_entry(
            float(q.y[-1]), q.ret.omega_l[1], "end of the stable stick-slip branch",
            "the continuation of the stable stick-slip orbits stops here (the return map "
            "becomes nearly discontinuous); no fold was resolved", resolved=False,
            omega_max=q.ret.omega_l[1], omega_min=0.0, period=q.ret.period)

    if ends:
        last, first = max(ends, key=lambda q: q.y[-1]), min(ends, key=lambda q: q.y[-1])
        if not highs or last.y[-1] > E["u_c"]:
            E = end_entry(last)
        if not lows or first.y[-1] < D["u_c"]:
            D = end_entry(first)
    return D, E


def _grazing_entries(paths: list[list[Segment]]) -> list[dict[str, Any]]:
    """The grazing orbits that end a segment."""
    grazing = []
    for path in paths:
        for seg in path:
            if seg.points and seg.points[-1].grazing and seg.end.startswith("grazing"):
                g = seg.points[-1]
                grazing.append(_point_entry(g.y[-1], g.ret.omega_l[1], "grazing",
                                            "an orbit touches omega_l = 0 with zero stick time",
                                            omega_max=g.ret.omega_l[1], omega_min=0.0,
                                            period=g.ret.period, branches=[seg.name]))
    return grazing


def _label_rows(table: pd.DataFrame, points: Mapping[str, Any]) -> None:
    """Put A-E in the ``label`` column of the rows at their voltage (B and C on the
    equilibria)."""
    for key in "ABCDE":
        u = points[key].get("u_c")
        if u is None:
            continue
        hit = np.isclose(table.u_c, u, rtol=0, atol=1e-12)
        if key in "BC":
            hit &= table.kind == KIND_EQUILIBRIUM
        table.loc[hit, "label"] = key


# ---------------------------------------------------------------------------------------------
# The diagram
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Diagram:
    """The bifurcation diagram of one parameter set.

    ``table``: one row per computed equilibrium or orbit (the columns of
    :data:`stickslip.results.DIAGRAM_COLUMNS`; ``orbit``: :data:`~stickslip.results.ORBIT_SLIP`
    or :data:`~stickslip.results.ORBIT_STICK_SLIP` for periodic rows); ``points``: the labelled
    points and the rest of ``points.json`` (see :func:`bifurcation_diagram`).
    """

    params: Parameters
    settings: ContinuationSettings
    table: pd.DataFrame
    points: dict[str, Any]

    def write(self, folder: str | Path) -> tuple[Path, Path]:
        """Write ``continuation.csv`` and ``points.json`` into ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        csv = folder / "continuation.csv"
        self.table.to_csv(csv, index=False, float_format="%.12g")
        js = folder / "points.json"
        js.write_text(json.dumps(to_jsonable(self.points), indent=2, allow_nan=False) + "\n")
        return csv, js


def load_diagram(folder: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """``continuation.csv`` and ``points.json`` of ``folder`` (as written by
    :meth:`Diagram.write`)."""
    folder = Path(folder)
    table = pd.read_csv(folder / "continuation.csv", keep_default_na=False,
                        na_values=[""], dtype={"branch": str, "kind": str, "orbit": str,
                                               "label": str})
    for col in ("orbit", "label"):
        table[col] = table[col].fillna("")
    return table, json.loads((folder / "points.json").read_text())


def bifurcation_diagram(params: Parameters, settings: ContinuationSettings | None = None
                        ) -> Diagram:
    """The bifurcation diagram of model (1)-(4) in ``u_c`` (Fig. 9; module docstring).

    Parameters
    ----------
    params : Parameters
        The parameter set (its friction laws, eqs. 3-4).
    settings : ContinuationSettings, optional
        Range, resolution and tolerances.

    Returns
    -------
    Diagram
        ``table`` as in ``continuation.csv``; ``points`` as in ``points.json``: ``A``-``E``
        (each ``{u_c [V], omega_l [rad/s], type, description, ...}``; ``omega_l`` is
        ``omega_eq`` for A-C and the maximum of ``omega_l`` over the orbit for D, E; an absent
        point has ``u_c = null`` and an ``absent_reason``), ``grazing`` and ``folds`` (every
        grazing orbit and turning point), ``hopf`` (all Hopf points with their criticality),
        ``branches`` (kind, ends, size of each branch), ``checks`` (the thresholds of
        :func:`stickslip.thresholds.compute_thresholds` to compare with), ``settings``,
        ``statistics`` (return-map evaluations, orbits) and ``notes``.

    Raises
    ------
    NotImplementedError
        For a lower law whose orbits are not periodic in the state (friction depending on the
        angle), before any work.
    """
    s = settings or ContinuationSettings()
    started = time.perf_counter()
    followed_states(params)  # a law with no orbits to follow is refused before any work
    th = compute_thresholds(params)
    u_E = float(th.u_E.value)
    top = equilibrium_branch(params, [s.u_max])
    omega_top = float(top.omega_eq.max()) if len(top) else 10.0
    hopfs = hopf_points(params, 1.5 * omega_top + 1.0)
    shooting = Shooting.of(params, s)
    paths, notes = periodic_branches(shooting, hopfs)

    las = th.intervals.las_equilibrium_set + th.intervals.lyapunov_stable_equilibrium_set

    def set_stable(u: float) -> bool:
        return any(lo <= u <= hi for lo, hi in las)

    rows = _equilibrium_rows(params, s, u_E, hopfs, set_stable)
    law = params.lower_friction
    state_names = tuple(law.state_names[i] for i in shooting.maps.states)
    orbit_rows, branches = _periodic_rows(paths, state_names)
    table = pd.DataFrame(rows + orbit_rows)[[*DIAGRAM_COLUMNS,
                                             *(f"section_{n}" for n in state_names)]]

    points: dict[str, Any] = {"parameter_set": params.name, "units": dict(POINT_UNITS)}
    points["A"] = _point_A(table, u_E, s)
    hopf_entries = _hopf_entries(paths, hopfs)
    points["B"], points["C"] = _points_B_C(params, hopf_entries, s)
    fold_entries = _fold_entries(paths)
    points["D"], points["E"] = _points_D_E(fold_entries, paths, s)
    _label_rows(table, points)
    points.update(grazing=_grazing_entries(paths), folds=fold_entries, hopf=hopf_entries,
                  branches=branches)
    points["checks"] = {
        key: getattr(th, key).value for key in ("u_E", "u_h1", "u_h2", "u_g1", "u_g2",
                                                "omega_h1", "omega_h2")
    }
    points["parameters"] = params.to_dict()
    points["friction_states"] = list(state_names)
    if params.lower_law is not None:
        points["lower_friction"] = {"law": type(law).__name__, **dataclasses.asdict(law)}
    if state_names:
        notes = [*notes, "the checks (criterion 10) take the steady friction curve T_c and "
                 "leave out the friction states; B and C here are from the linearisation with "
                 "them"]
    points["settings"] = s.to_dict()
    # The cost in map evaluations, not seconds: identical inputs give identical results (the
    # time is in the log and the rule's benchmark file).
    points["statistics"] = {"map_evaluations": shooting.maps.evaluations,
                            "orbits": int((table.kind == KIND_PERIODIC).sum())}
    points["notes"] = notes
    log.info("%s: %d rows, %d branches, %.2f s, %d map evaluations", params.name, len(table),
             table.branch.nunique(), time.perf_counter() - started, shooting.maps.evaluations)
    return Diagram(params=params, settings=s, table=table, points=points)


def run_continuation(spec: Any, name: str, settings: Mapping[str, Any] | None,
                     overrides: Mapping[str, float] | None = None) -> Diagram:
    """Resolve a parameter set (:func:`stickslip.model.parameter_set`; with ``overrides`` a
    friction variant of it) and compute its diagram (what the workflow's ``continue_orbits``
    rules run; the figure is drawn from the written files, :mod:`stickslip.report.diagrams`)."""
    params = parameter_set(spec, name=name)
    if overrides:
        params = friction_variant(params, overrides, name)
    return bifurcation_diagram(params, ContinuationSettings.from_mapping(settings))
