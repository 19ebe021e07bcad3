"""The vocabulary of the result files: columns with their units, kinds, regimes, statuses.

One place for the words every stage and the report use to write and read results
(README, "Outputs and units"):

- the regimes of a steady state (``experiment.csv``'s ``regime``) and the starts of a run;
- the columns of ``experiment.csv`` (:data:`EXPERIMENT_COLUMN_DOCS`: unit, meaning);
- the columns of a bifurcation diagram, ``continuation.csv`` (:data:`DIAGRAM_UNITS`,
  :data:`DIAGRAM_COLUMNS`), its kinds of branch and of orbit;
- the status document a job writes in place of a result it could not make
  (:func:`status_document`, :func:`failure_of`);
- :func:`to_jsonable`, the form in which a result document is written as JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: The steady-state regimes (an empty string: not settled).
REGIMES: tuple[str, ...] = ("stuck", "equilibrium", "stick_slip", "cycle")
#: The regimes at constant velocity (an equilibrium of eq. 1, or the equilibrium set).
EQUILIBRIUM_REGIMES: tuple[str, ...] = ("stuck", "equilibrium")
#: The regimes with torsional vibration (limit cycles).
VIBRATING: tuple[str, ...] = ("stick_slip", "cycle")
#: The starts of a steady-state run (docs/data-format.md).
STARTS: tuple[str, ...] = ("rest", "spun_up")

#: Columns of ``experiment.csv``: name -> (unit, meaning).
EXPERIMENT_COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "run": ("", "run id (runs.csv)"),
    "u_c": ("V", "constant input voltage after the last change of u"),
    "start": ("", "rest, or spun_up (a spin-up at a high voltage before the step to u_c)"),
    "regime": ("", "stuck, equilibrium, stick_slip or cycle; empty when not settled"),
    "omega_mean": ("rad/s", "mean lower-disc velocity over the steady part (angle / time)"),
    "omega_max": ("rad/s", "mean of the local maxima of omega_l over the steady cycles"),
    "omega_min": ("rad/s", "mean of the local minima of omega_l over the steady cycles"),
    "period": ("s", "mean period of the steady cycles"),
    "period_std": ("s", "standard deviation of the periods of the steady cycles"),
    "stick_fraction": ("-", "mean fraction of a period with the lower disc at rest"),
    "n_cycles": ("-", "complete cycles in the steady part (all cycles seen when not settled)"),
    "settled": ("", "whether the run reached a steady state within the record"),
    "settle_reason": ("", "how the steady state was recognised, or why none was"),
    "order": ("-", "position of the run in the recorded order (row of runs.csv)"),
    "step_time": ("s", "log time of the last change of u (start of the analysed part)"),
    "settled_from": ("s", "log time at which the transient is over"),
    "transient": ("s", "settled_from - step_time"),
    "settled_duration": ("s", "length of the steady part"),
    "angle_step": ("rad", "encoder step q of the lower disc (2 pi / counts per revolution)"),
    "sample_interval": ("s", "median sample interval dt"),
    "velocity_window": ("s", "window W of the velocity estimate"),
    "omega_resolution": ("rad/s", "velocity resolution dw: largest quantisation error of omega"),
    "period_resolution": ("s", "time resolution of one period (mean over the steady cycles)"),
    "extrapolated": ("", "whether regime and values are the limit of a decaying (or converging) "
                     "oscillation fitted to the extrema, not yet reached within the record "
                     "(settle_reason says from what)"),
    "decay_rate": ("1/s", "rate at which the amplitude of the oscillation after the last stick "
                   "decays towards its limit (near an equilibrium: -Re lambda of eq. 1 "
                   "linearised; negative: growing); empty when no decay fit was made"),
    "decay_rate_se": ("1/s", "standard error of decay_rate"),
    "omega_mean_se": ("rad/s", "standard error of an extrapolated omega_mean (the level the "
                      "decay fit converges to); empty when omega_mean is measured"),
}
#: Column order of ``experiment.csv``.
EXPERIMENT_COLUMNS: tuple[str, ...] = tuple(EXPERIMENT_COLUMN_DOCS)

#: Columns of a bifurcation diagram (``continuation.csv``) and their units.
DIAGRAM_UNITS: dict[str, str] = {
    "branch": "-",
    "kind": "-",
    "u_c": "V",
    "omega_max": "rad/s",
    "omega_min": "rad/s",
    "omega_eq": "rad/s",
    "period": "s",
    "stable": "-",
    "max_abs_multiplier": "-",
    "stick_fraction": "-",
    "max_real_eigenvalue": "1/s",
    "label": "-",
}
#: Further columns: the kind of orbit (:data:`ORBIT_SLIP` or :data:`ORBIT_STICK_SLIP`) and the
#: orbit's point on the section Sigma (``omega_u`` and ``omega_l`` there, rad/s: with ``alpha``
#: from the section's equation a state on the orbit, to restart it from).
DIAGRAM_EXTRA_UNITS: dict[str, str] = {"orbit": "-", "section_omega_u": "rad/s",
                                       "section_omega_l": "rad/s"}
#: Column order of ``continuation.csv``.
DIAGRAM_COLUMNS: tuple[str, ...] = (*(c for c in DIAGRAM_UNITS if c != "label"),
                                    *DIAGRAM_EXTRA_UNITS, "label")
#: Kinds of a diagram's rows.
KIND_EQUILIBRIUM = "equilibrium"
KIND_EQUILIBRIUM_SET = "equilibrium_set"
KIND_PERIODIC = "periodic"
#: Kinds of a periodic orbit: without stick, and with stick-slip (the regime's word).
ORBIT_SLIP = "slip"
ORBIT_STICK_SLIP = "stick_slip"
#: The kinds of orbit in words: the notes of ``points.json``, the log and the report speak of
#: "a stick-slip branch", the files' ``orbit`` column holds the kind itself.
ORBIT_WORDS = {ORBIT_SLIP: "slip", ORBIT_STICK_SLIP: "stick-slip"}

FAILED, SKIPPED = "failed", "skipped"


def status_document(status: str, stage: str, message: str, log_file: str | None = None,
                    condition: str | None = None) -> dict[str, Any]:
    """What a JSON output of a job that failed (or was skipped because an upstream result
    failed) holds instead of its result."""
    return {"status": status, "stage": stage, "condition": condition, "message": message,
            "log": log_file}


def failure_of(document: Mapping[str, Any] | str | Path) -> dict[str, Any] | None:
    """The status document if ``document`` (a parsed result or a JSON file) says its job failed
    or was skipped (:func:`status_document`, or a ``params.json`` of a condition that could not
    be identified); None for a result."""
    if not isinstance(document, Mapping):
        path = Path(document)
        if path.suffix != ".json" or not path.is_file():
            return None
        try:
            document = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(document, Mapping):
            return None
    if document.get("status") in (FAILED, SKIPPED):
        return dict(document)
    return None




def to_jsonable(x: Any) -> Any:
    """``x`` in the form a result's JSON file holds it: dicts with string keys, lists for lists
    and tuples, numpy scalars as Python numbers, non-finite floats (NaN, inf) as None (JSON
    ``null``, which ``json.dumps(..., allow_nan=False)`` accepts); anything else unchanged."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
