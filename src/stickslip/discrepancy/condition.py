"""One condition end to end: :func:`analyse` and the documents of
``results/conditions/<condition>/discrepancy.json`` and ``extended/continuation.csv``."""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..effects import REGISTRY
from ..experiment import ConditionExperiment, read_table
from ..logs import Condition
from ..model import UNITS, Parameters
from ..results import (
    DIAGRAM_COLUMNS,
    to_jsonable,
)
from .candidates import (
    CANDIDATES,
    CURVE,
    DESCRIPTIONS,
    EXTENSION_UNITS,
    NONE,
    SHAPE,
    UNEXPLAINED,
    Model,
    extension_parameters,
)
from .evidence import write_figure_data
from .fitting import NUISANCE_UNITS, PAPER_PARAMETERS, Fit, Fitter
from .gain import (
    SimulationModel,
    diagram_errors,
    extended_diagram,
    simulated_experiment,
    valid_model,
)
from .localization import Location, locate
from .observations import BLOCKS, curve_terms, observations
from .selection import Diagnosis, diagnose, held_entries, undetermined_parameters
from .settings import DiscrepancySettings

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


@dataclass
class ConditionDiscrepancy:
    """Everything the workflow writes for one condition."""

    document: dict[str, Any]
    diagnosis: Diagnosis
    extended_table: pd.DataFrame | None
    simulated: dict[str, ConditionExperiment]  # "before", "after"
    location: Location | None = None  # where the unexplained lives (localization)


def _fitted(fitter: Fitter, fit: Fit) -> dict[str, dict[str, Any]]:
    """The paper's parameters of a fit: value, standard error, ``fitted`` or ``held``."""
    v = fitter.values(fit)
    out: dict[str, dict[str, Any]] = {}
    for n in PAPER_PARAMETERS:
        if n in fitter.held:
            out[n] = {"value": float(v[n]), "standard_error": None, "status": "held"}
            continue
        se = fit.standard_error(SHAPE.get(n, n)) if (n in fit.names or SHAPE.get(n)
                                                      in fit.nl_names) else None
        out[n] = {"value": float(v[n]), "standard_error": se, "status": "fitted"}
    return out


def _held_document(fitter: Fitter) -> dict[str, dict[str, Any]]:
    """What every fit of the stage held, with units, source and reason."""
    return {n: {"value": float(e["value"]), "unit": UNITS.get(n, NUISANCE_UNITS.get(n, "")),
                "source": e["source"], "reason": e["reason"]}
            for n, e in fitter.held.items()}


def _percent(x: float | None) -> str:
    if x is None:
        return "n/a"
    return f"{100 * x:.1f} %" if abs(x) < 0.1 else f"{100 * x:.0f} %"


def _sentence(verdict: list[str], d: Diagnosis, ext: Mapping[str, Mapping[str, float]],
              before: Mapping[str, Any] | None, after: Mapping[str, Any] | None) -> str:
    first = {t.candidate: t for t in d.first_round}
    if verdict == [NONE]:
        best = max(first.values(), key=lambda t: t.gain, default=None)
        tail = (f" (largest: {best.candidate}, held-out gain {_percent(best.gain)}, p = "
                f"{best.p_value:.2g})" if best else "")
        text = ("The nominal model is adequate: no candidate cause gives a significant "
                f"held-out gain{tail}, and no structure remains in the residuals.")
        st = d.settings
        for t in first.values():  # real but too small to matter: say so, do not name it
            if t.p_value < st.alpha and t.signature and t.gain <= st.min_gain:
                note = f" ({t.signature_note})" if t.signature_note else ""
                text += (f" The {t.candidate} term is detectable at p < {st.alpha:g}{note}, "
                         f"but its gain of {_percent(t.gain)} is below the "
                         f"{_percent(st.min_gain)} that counts: too small to matter in these "
                         "data.")
        return text
    if verdict == [UNEXPLAINED]:
        g = next(t for t in d.tests if t.candidate == "generic")
        return ("The model misses something that none of the candidate causes explains: "
                f"generic terms cut the held-out error by {_percent(g.gain)} ({g.signature_note}"
                f", p = {g.p_value:.2g}); the nominal model is kept.")
    gains = [t for t in d.tests if t.significant and t.candidate in verdict]
    forms = {t.candidate: t.form for t in gains}
    parts = []
    for name in verdict:
        p = ext.get(name, {})
        detail = ", ".join(f"{k} = {v:.3g} +- {p.get(k + '_se', float('nan')):.2g}"
                           for k, v in p.items() if not k.endswith("_se")
                           and k + "_se" in p)
        form = REGISTRY[name].form_description(forms[name]) if forms.get(name) else ""
        what = f"{DESCRIPTIONS[name]}, as {form}" if form else DESCRIPTIONS[name]
        parts.append(f"{what} ({detail})" if detail else what)
    text = ("The model misses " + "; and ".join(parts) + ". Adding it cuts the held-out "
            "equation error by " + " and ".join(_percent(t.gain) for t in gains)
            + " (median over runs).")
    if before and after:
        clauses = [c for c in (_boundary_clause(before, after), _amplitude_clause(before, after))
                   if c]
        if clauses:
            text += " " + " ".join(clauses)
    if d.residual_structure:
        text += " Some structure remains that the named causes do not remove."
    return text


def _volts(x: float | None) -> str:
    return "none" if x is None else f"{x:.2f} V"


def _bracket_text(lo: float | None, hi: float | None) -> str:
    lo_text = "-inf" if lo is None else f"{lo:.2f}"
    hi_text = "inf" if hi is None else f"{hi:.2f}"
    return f"({lo_text}, {hi_text}] V"


def _boundary_clause(before: Mapping[str, Any], after: Mapping[str, Any]) -> str | None:
    """Fold E before and after against the measured bracket of the vibration-free boundary,
    in plain words; without E, the simulated experiments' boundaries against the measured
    one."""
    b_E, a_E = before.get("E") or {}, after.get("E") or {}
    if b_E.get("model") is not None and a_E.get("model") is not None:
        lo, hi = (a_E.get("measured_bracket") or [None, None])[:2]
        if lo is None and hi is None:
            return (f"Fold E moves from {_volts(b_E['model'])} (identified model) to "
                    f"{_volts(a_E['model'])} (extended model); the measurements do not bracket "
                    "the vibration-free boundary.")

        def where(err: float | None) -> str:
            if err is None:
                return "cannot be placed"
            if err == 0.0:
                return "lies inside it"
            return f"lies {abs(err):.2f} V {'above' if err > 0 else 'below'} it"

        same = where(b_E.get("error")) == where(a_E.get("error"))
        return (f"Fold E, where stick-slip ends, is at {_volts(b_E['model'])} in the identified "
                f"model and at {_volts(a_E['model'])} in the extended one; the measured "
                f"vibration-free boundary is in {_bracket_text(lo, hi)}: the extended model's E "
                f"{where(a_E.get('error'))}"
                + (", as the identified model's did." if same
                   else f", the identified model's {where(b_E.get('error'))}."))
    b, a = before.get("no_vibration_above") or {}, after.get("no_vibration_above") or {}
    if b.get("error") is None or a.get("error") is None:
        return None
    if b["model"] == a["model"]:
        return (f"In the simulated experiment the vibration-free boundary stays at "
                f"{_volts(a['model'])} (measured: {_volts(a['measured'])}).")
    return (f"In the simulated experiment the vibration-free boundary moves from "
            f"{_volts(b['model'])} (identified model) to {_volts(a['model'])} (extended model); "
            f"measured: {_volts(a['measured'])}.")


def _amplitude_clause(before: Mapping[str, Any], after: Mapping[str, Any]) -> str | None:
    b, a = before.get("rms_omega_max"), after.get("rms_omega_max")
    if b is None or a is None:
        return None
    text = "The RMS error of omega_max over the steady-state runs"
    if round(a, 2) == round(b, 2):
        return f"{text} stays at {a:.2f} rad/s."
    return f"{text} {'falls' if a < b else 'rises'} from {b:.2f} to {a:.2f} rad/s."


def _curve_document(d: Diagnosis, settings: DiscrepancySettings) -> dict[str, Any]:
    """The flexible friction curve's tests: whether they ran, whether the final model keeps
    the curve (``refined``), the test before any cause and, when the curve was kept there and
    causes were named, the test again against the causes alone (``recheck``), and the fitted
    correction to eq. (4) [N m] at the knots [rad/s] (of the final model when refined, else of
    the first test)."""
    t = d.curve_test
    if t is None:
        return {"tested": False, "refined": False}
    knots = d.fitter.obs.curve_knots
    source = d.extended if d.curve_refined else t.fit
    correction = sum((source.physical.get(n, 0.0) * col
                      for n, col in curve_terms(knots, knots).items()), np.zeros(knots.size))
    recheck = d.curve_recheck
    return {"tested": True, "refined": d.curve_refined,
            **t.to_dict(settings.alpha, settings.min_gain),
            "recheck": recheck.to_dict(settings.alpha, settings.min_gain) if recheck else None,
            "knots": [float(k) for k in knots], "knots_unit": "rad/s",
            "correction_at_knots": [float(c) for c in correction], "correction_unit": "N m"}


def _curve_sentence(d: Diagnosis) -> str:
    """What the flexible friction curve's tests found, in plain words ('' when nothing)."""
    t, recheck = d.curve_test, d.curve_recheck
    if t is None or not t.significant:
        return ""
    first = (f"a flexible curve in |omega_l| cuts the held-out error of the lower disc's "
             f"equation by {_percent(t.gain)} (p = {t.p_value:.2g})")
    if d.curve_refined:
        return (f"The shape of the friction curve (eq. 4) misfits: {first}; it refines the "
                "nominal model, and the causes are tested against it. ")
    causes = " and ".join(d.causes)
    return (f"Before any cause, {first}; with {causes} in the model it no longer gains "
            f"({_percent(recheck.gain) if recheck else 'n/a'}): the misfit was the cause's, and "
            "eq. 4's shape stands. ")


def analyse(condition: Condition, identified: Parameters, experiment_table: pd.DataFrame,
            experiment_summary: Mapping[str, Any], E_identified: float | None = None,
            settings: DiscrepancySettings | None = None, *,
            held: Mapping[str, float | Mapping[str, Any]] | None = None,
            continuation: Mapping[str, Any] | None = None) -> ConditionDiscrepancy:
    """Diagnose one condition against its identified model and measure the extension's gain
    (module docstring).

    ``held``: parameters every fit keeps at their values (paper name -> value, or a
    ``params.json`` entry; :func:`undetermined_parameters` reads those a ``params.json``
    marks ``undetermined``). A model that is not valid is not simulated: the document's
    ``simulations`` says which and why. ``continuation``: the settings of the identified
    model's diagram (its ``points.json``), which the extended model's diagram shares."""
    settings = settings or DiscrepancySettings()
    obs = observations(condition, identified.k_m, settings)
    start = {k: float(v) for k, v in identified.to_dict().items() if k != "name"}
    d = diagnose(obs, start, settings, held=held)
    fitter = d.fitter
    location = locate(d)  # says "nothing to locate" unless the generic test is significant
    ext = extension_parameters(d.extended)
    steady = [r.run for r in condition.steady_state_runs]
    doc: dict[str, Any] = {
        "condition": condition.id,
        "verdict": d.verdict,
        "residual_structure": d.residual_structure,
        "candidates": {},
        "tests": [t.to_dict(settings.alpha, settings.min_gain) for t in d.tests],
        "extension": ext,
        "extension_units": {n: EXTENSION_UNITS[n] for n in ext},
        "held": _held_document(fitter),
        "identifiability": dict(fitter.identifiability),
        "nominal_refit": _fitted(fitter, d.nominal),
        "extended_fit": _fitted(fitter, d.extended),
        "friction_curve": _curve_document(d, settings),
        "equations": {b: int(getattr(obs, b).size) for b in BLOCKS},
        "location": location.to_dict(),
        "runs": obs.n_runs,
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
    }
    for t in d.tests:
        if t.base == "nominal" and t.candidate in CANDIDATES:
            doc["candidates"][t.candidate] = {
                **t.to_dict(settings.alpha, settings.min_gain),
                "fitted": extension_parameters(t.fit).get(t.candidate, {})}
    before = after = None
    extended_table = None
    simulated: dict[str, ConditionExperiment] = {}
    runs: dict[str, dict[str, Any]] = {}
    if not settings.simulate or not steady:
        why = "simulate is off" if not settings.simulate else "no steady-state runs"
        runs = {k: {"simulated": False, "reason": why} for k in ("before", "after")}
    else:
        sim_before = simulated_experiment(SimulationModel(identified, identified.lower_friction),
                                          condition)
        before = diagram_errors(sim_before.table, sim_before.summary, experiment_table,
                                experiment_summary, E_identified)
        simulated["before"] = sim_before
        runs["before"] = {"simulated": True, "model": "identified (params.json)"}
        sim_fit = simulated_fit(fitter, d.extended)
        extended, why = (valid_model(fitter, sim_fit, identified, steady) if d.causes
                         else (None, "no cause named: the nominal model stands"))
        runs["after"] = {"simulated": extended is not None, "model": sim_fit.model.name}
        if sim_fit is not d.extended and d.causes:
            runs["after"]["note"] = ("the flexible friction curve is not simulated (the "
                                     "simulator's laws take eq. 4's form): eq. 4 refitted with "
                                     "the named causes")
        if extended is None:
            runs["after"]["reason"] = why
        else:
            u_top = float(max(experiment_table["u_c"].max(), 1.0)) + settings.sweep_step
            sim_after = simulated_experiment(extended, condition)
            extended_table, meta = extended_diagram(extended, continuation, u_top,
                                                    settings.sweep_step)
            after = diagram_errors(sim_after.table, sim_after.summary, experiment_table,
                                   experiment_summary, meta["E"]["u_c"])
            simulated["after"] = sim_after
            doc["extended_diagram"] = meta
        doc["held_out_prediction"] = _held_out_prediction(
            fitter, d, condition, identified, experiment_table, experiment_summary, runs)
    doc["simulations"] = runs
    doc["residuals_by_run"] = _residuals_by_run(d, condition)
    doc["diagram_errors"] = {"before": before, "after": after,
                             "before_model": "identified (params.json)",
                             "after_model": ("extended: " + runs["after"]["model"])
                             if after is not None else None}
    doc["summary"] = _curve_sentence(d) + _sentence(d.verdict, d, ext, before, after)
    skipped = runs.get("after", {})
    if d.causes and settings.simulate and steady and not skipped.get("simulated"):
        doc["summary"] += f" The extended model was not simulated: {skipped.get('reason')}."
    design_held = sorted(n for n, e in fitter.held.items() if n in PAPER_PARAMETERS)
    if design_held:
        doc["summary"] += (" Held at their identified values, as these data do not determine "
                           "them: " + ", ".join(design_held) + ".")
    return ConditionDiscrepancy(doc, d, extended_table, simulated, location)


def simulated_fit(fitter: Fitter, fit: Fit) -> Fit:
    """The fit whose model the simulator runs: ``fit`` itself, or, when it has the flexible
    friction curve, which the kernel's laws cannot take, the same model refitted without it
    (eq. 4's shape with the named causes)."""
    if CURVE not in fit.model.extensions:
        return fit
    return fitter.fit(fit.model.without(CURVE), nl0=fit.nl)


def _residuals_by_run(d: Diagnosis, condition: Condition) -> list[dict[str, Any]]:
    """Per run: its equations and their held-out weighted sums of squares per block, nominal
    and extended (the residuals of the equations of motion over all runs)."""
    obs = d.fitter.obs
    unit_run = d.fitter.row_units()[1]
    per_run = {key: np.zeros((obs.n_runs, len(BLOCKS))) for key in ("nominal", "extended")}
    np.add.at(per_run["nominal"], unit_run, d.nominal_held_out)
    np.add.at(per_run["extended"], unit_run, d.extended_held_out)
    rows = []
    for k, run in enumerate(condition.runs):
        row: dict[str, Any] = {"run": run.run, "purpose": run.purpose, "u_c": run.u_c}
        for b_i, b in enumerate(BLOCKS):
            n = int(np.sum(getattr(obs, b).run == k))
            row[f"{b}_equations"] = n
            row[f"{b}_nominal"] = float(per_run["nominal"][k, b_i])
            row[f"{b}_extended"] = float(per_run["extended"][k, b_i])
        rows.append(row)
    return rows


def _held_out_prediction(fitter: Fitter, d: Diagnosis, condition: Condition,
                         identified: Parameters, table: pd.DataFrame,
                         summary: Mapping[str, Any],
                         runs: dict[str, dict[str, Any]] | None = None
                         ) -> dict[str, Any] | None:
    """Both models fitted on the identification runs only, predicting the steady-state runs
    (free-run amplitude, period and regime) through the experiment's analysis. A fit that is
    not a valid model is skipped, with the reason in ``runs`` (``held_out_<model>``)."""
    ident = np.array([p == "identification" for p in fitter.obs.purposes])
    if ident.sum() < 2 or (~ident).sum() < 1:
        return None
    steady = [r.run for r in condition.steady_state_runs]
    out: dict[str, Any] = {"fitted_on": "identification runs",
                           "predicted": "steady-state runs"}
    for key, model in (("nominal", Model()), ("extended", d.extended.model)):
        if key == "extended" and not d.causes:
            break
        fit = fitter.fit(model.without(CURVE), ident,
                         nl0=d.extended.nl if key == "extended" else d.nominal.nl)
        sim_model, why = valid_model(fitter, fit, identified, steady)
        if runs is not None:
            runs[f"held_out_{key}"] = {"simulated": sim_model is not None,
                                       "model": fit.model.name}
            if why:
                runs[f"held_out_{key}"]["reason"] = why
        if sim_model is None:
            continue
        sim = simulated_experiment(sim_model, condition)
        out[key] = diagram_errors(sim.table, sim.summary, table, summary)
    return out


def write_outputs(result: ConditionDiscrepancy, document: str, extended_table: str) -> None:
    """``discrepancy.json`` and ``extended/continuation.csv`` (empty but for its header when
    no cause is named: the nominal model stands)."""
    Path(document).write_text(json.dumps(to_jsonable(result.document), indent=1) + "\n")
    table = result.extended_table
    if table is None:
        table = pd.DataFrame(columns=DIAGRAM_COLUMNS)
    Path(extended_table).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(extended_table, index=False, float_format="%.6g")


def run_condition(folder: str, loader: Mapping[str, Any], params_file: str, experiment_csv: str,
                  experiment_summary: Mapping[str, Any],
                  identified_points: Mapping[str, Any], settings: Mapping[str, Any] | None,
                  document: str, extended_table: str, evidence: str, timeseries: str, *,
                  held: Mapping[str, float | Mapping[str, Any]] | None = None
                  ) -> ConditionDiscrepancy:
    """What the ``diagnose_discrepancy`` rule runs: load, :func:`analyse`, write the documents
    (:func:`write_outputs`) and what the figures show (``evidence``, ``timeseries``:
    :func:`stickslip.discrepancy.evidence.write_figure_data`).

    Held in every fit: the parameters ``params_file`` marks ``"status": "undetermined"``
    (:func:`undetermined_parameters`), and ``held`` (which overrides them)."""
    from ..logs import load_condition

    condition = load_condition(folder, loader)
    identified = Parameters.load(params_file)
    keep = {**undetermined_parameters(params_file), **held_entries(held)}
    table = read_table(experiment_csv)
    E = identified_points.get("E", {}).get("u_c")
    result = analyse(condition, identified, table, experiment_summary, E,
                     DiscrepancySettings.from_mapping(settings), held=keep,
                     continuation=identified_points.get("settings"))
    write_outputs(result, document, extended_table)
    write_figure_data(result, condition, evidence, timeseries)
    return result
