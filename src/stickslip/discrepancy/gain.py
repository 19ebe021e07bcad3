"""The gain of an extended model: the fitted model as a simulation model, the steady-state
runs simulated and put through the experiment's analysis, the errors against the
measured diagram, and the extended model's diagram (by path following, or by quasi-static
sweeps where its orbits are not periodic in the state)."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..effects import candidates
from ..experiment import ConditionExperiment, analyse_condition
from ..logs import Condition
from ..model import ExtendedStribeck, Parameters, StribeckViscous
from ..results import (
    DIAGRAM_COLUMNS,
    KIND_EQUILIBRIUM,
    KIND_EQUILIBRIUM_SET,
    KIND_PERIODIC,
    ORBIT_SLIP,
    ORBIT_STICK_SLIP,
    VIBRATING,
)
from ..signals import angle_step, quantise
from ..simulate import State, VoltageSchedule, simulate
from .candidates import effects_of, extension_parameters
from .fitting import Fit, Fitter

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SimulationModel:
    """A fitted model ready to simulate: parameters, lower-disc law, for thermal drift the
    changes per unit heat and each run's mean heat (``run id -> Theta``), the law's fields a
    run has of its own (``run id -> fields``: a ripple's phase per run) and, for friction that
    depends on the angle, the lower disc's angle at each run's start on the fit's scale
    (``run id -> [rad]``)."""

    params: Parameters
    lower: StribeckViscous | ExtendedStribeck
    thermal: Mapping[str, float] | None = None  # d_ and d2_ b_l, T_cl, log_omega_sl
    heat_of_run: Mapping[str, float] = field(default_factory=dict)
    fields_of_run: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    start_angle_of_run: Mapping[str, float] = field(default_factory=dict)

    def law_at(self, heat: float) -> StribeckViscous | ExtendedStribeck:
        """The lower law at a heat level (thermal drift: the friction of that oil state)."""
        if not self.thermal:
            return self.lower
        th = self.thermal

        def change(name: str) -> float:  # a polynomial in the heat (linear, or order 2)
            return th[f"d_{name}"] * heat + th.get(f"d2_{name}", 0.0) * heat**2

        return replace(self.lower, b_l=self.lower.b_l + change("b_l"),
                       T_cl=self.lower.T_cl + change("T_cl"),
                       omega_sl=self.lower.omega_sl * math.exp(change("log_omega_sl")))

    def law_of_run(self, run: str) -> StribeckViscous | ExtendedStribeck:
        law = self.law_at(self.heat_of_run.get(run, 1.0))
        return replace(law, **self.fields_of_run[run]) if run in self.fields_of_run else law

    def steady_law(self) -> StribeckViscous | ExtendedStribeck:
        """The law at the steady-state runs' mean heat (the diagram's oil state)."""
        return self.law_at(float(np.mean(list(self.heat_of_run.values()) or [1.0])))


def simulation_model(fitter: Fitter, fit: Fit, base: Parameters,
                     steady_runs: Sequence[str] = ()) -> SimulationModel:
    """The fit as a parameter set (mechanics and friction from the fit; ``k_m`` from ``base``)
    and a lower-disc law with the extensions (:class:`stickslip.model.ExtendedStribeck`).

    The fits respect :func:`constraints`, so the model is valid as fitted (nothing is clipped
    here); a fit with no valid model near it (an inertia or the stiffness <= 0, or held values
    that contradict each other) raises ``ValueError`` saying which check fails."""
    v = fitter.values(fit)
    p = extension_parameters(fit)
    effects = effects_of(fit.model)
    fields = {e.name: e.default for c in candidates() for e in c.parameters
              if e.name in c.parameter_fields}
    for effect in effects:
        fields.update(effect.parameter_fields_of(v))
    try:
        params = base.replace(
            J_u=v["J_u"], k_theta=v["k_theta"], T_su=v["T_su"], dT_su=v["dT_su"],
            b_u=v["b_u"], db_u=v["db_u"], J_A=v["J_A"], T_sl=v["T_sl"], T_cl=v["T_cl"],
            omega_sl=v["omega_sl"], delta_sl=v["delta_sl"], b_l=v["b_l"], **fields,
            name=f"{base.name} + {fit.model.name}")
        law = params.lower_friction
        kw: dict[str, float] = {}
        for effect in effects:
            kw.update(effect.law_fields_of(p[effect.name]))
        lower = ExtendedStribeck.from_law(law, **kw) if kw else law
    except ValueError as err:
        raise ValueError(f"the {fit.model.name} fit is not a valid model: {err}") from None
    obs = fitter.obs
    ids = [r.run for r in obs.runs]
    own = {ids[k]: f for e in effects for k, f in e.law_fields_of_runs(fit).items()}
    # Where friction depends on the angle, each run starts where its logged angle did.
    start = ({ids[k]: float(obs.theta_l[obs.first[k]]) for k in range(obs.n_runs)}
             if getattr(lower, "ripple", 0.0) > 0.0 else {})
    # A drift with the oil's heat is a law per heat level, not a field of the law.
    drift = next((e for e in effects if e.drift_fields), None)
    if drift is None or fitter.ref is None:
        return SimulationModel(params, lower, fields_of_run=own, start_angle_of_run=start)
    heat = obs.heat(fitter.ref.power, p[drift.name][drift.drift_tau])
    heat_of_run = {ids[k]: float(np.mean(heat[obs.run_of_sample == k]))
                   for k in range(obs.n_runs) if not steady_runs or ids[k] in steady_runs}
    thermal = {n: p[drift.name][n] for n in drift.drift_fields if n in p[drift.name]}
    model = SimulationModel(params, lower, thermal, heat_of_run, own, start)
    for run, h in [*heat_of_run.items(), ("steady mean", None)]:
        law = model.steady_law() if h is None else model.law_at(h)
        try:  # the checks of a parameter set, on the friction of that oil state
            params.replace(T_sl=law.T_sl, T_cl=law.T_cl, omega_sl=law.omega_sl, b_l=law.b_l)
        except ValueError as err:
            raise ValueError(f"the {fit.model.name} fit is not a valid model at the heat of "
                             f"run {run}: {err}") from None
    return model


def valid_model(fitter: Fitter, fit: Fit, base: Parameters, steady_runs: Sequence[str]
                 ) -> tuple[SimulationModel | None, str | None]:
    """:func:`simulation_model`, or None and the reason it is not valid (logged)."""
    try:
        return simulation_model(fitter, fit, base, steady_runs), None
    except ValueError as err:
        log.warning("%s: not simulated: %s", fitter.obs.condition, err)
        return None, str(err)


def simulate_runs(model: SimulationModel, condition: Condition) -> Condition:
    """The condition's steady-state runs as the model would have recorded them: the logged
    voltage from rest, angles sampled at the log's times and quantised as the encoders were."""
    q_l = angle_step([r.theta_l for r in condition.runs])[0]
    q_u = angle_step([r.theta_u for r in condition.runs])[0]
    runs = []
    for run in condition.steady_state_runs:
        law = model.law_of_run(run.run)
        t = np.asarray(run.t, float) - float(run.t[0])
        schedule = VoltageSchedule.steps(t, np.asarray(run.u, float))
        # A run starts after a pause at rest: no lag left, the dwell grown to its limit.
        z0 = law.after_pause() if law.n_states else ()
        res = simulate(model.params, schedule, t, lower=law,
                       initial=State(theta_u=model.start_angle_of_run.get(run.run, 0.0), z_l=z0))
        runs.append(replace(run, theta_l=quantise(res.theta_l, q_l, phase=0.5),
                            theta_u=quantise(res.theta_u, q_u, phase=0.5)))
    return Condition(condition.info, tuple(runs))


def simulated_experiment(model: SimulationModel, condition: Condition, settings: Any = None
                         ) -> ConditionExperiment:
    """The experiment's own analysis (:mod:`stickslip.experiment`) of :func:`simulate_runs`."""
    return analyse_condition(simulate_runs(model, condition), settings)


def diagram_errors(model: pd.DataFrame, model_summary: Mapping[str, Any],
                   measured: pd.DataFrame, measured_summary: Mapping[str, Any],
                   E_model: float | None = None) -> dict[str, Any]:
    """Errors of a model's (simulated) experiment against the measured one, run by run:
    the vibration-free boundary, the co-existence voltages, the regimes, and the RMS errors
    of ``omega_max``, ``omega_min`` [rad/s] and the period [s] over runs that vibrate in both.
    ``E_model`` [V]: the model's fold E, if known, against the measured bracket."""
    m = measured.set_index("run")
    s = model.set_index("run").reindex(m.index)
    both = m["regime"].isin(VIBRATING) & s["regime"].isin(VIBRATING)

    def rms(col: str) -> float | None:
        d = (s.loc[both, col] - m.loc[both, col]).to_numpy(float)
        return float(np.sqrt(np.mean(d**2))) if d.size else None

    def boundary(summary: Mapping[str, Any]) -> float | None:
        v = summary.get("no_vibration_above", {}).get("value")
        return None if v is None else float(v)

    nov_m, nov_s = boundary(measured_summary), boundary(model_summary)
    coex_m = set(measured_summary.get("coexistence", {}).get("voltages") or [])
    coex_s = set(model_summary.get("coexistence", {}).get("voltages") or [])
    out: dict[str, Any] = {
        "no_vibration_above": {"measured": nov_m, "model": nov_s, "unit": "V",
                               "error": None if nov_m is None or nov_s is None
                               else nov_s - nov_m},
        "coexistence_voltages": {"measured": sorted(coex_m), "model": sorted(coex_s),
                                 "mismatched": len(coex_m ^ coex_s), "unit": "V"},
        "regime_agreement": float(np.mean(s["regime"].to_numpy() == m["regime"].to_numpy())),
        "runs_compared": int(both.sum()),
        "rms_omega_max": rms("omega_max"), "rms_omega_min": rms("omega_min"),
        "rms_period": rms("period"), "units": {"omega": "rad/s", "period": "s"},
    }
    if E_model is not None:
        b = measured_summary.get("no_vibration_above", {})
        lo, hi = b.get("lower_bound"), b.get("upper_bound")
        err = None
        if lo is not None and hi is not None:
            err = 0.0 if lo < E_model <= hi else (E_model - hi if E_model > hi else E_model - lo)
        out["E"] = {"model": E_model, "measured_bracket": [lo, hi], "error": err, "unit": "V"}
    return out


#: The ``kind`` and ``orbit`` of a row of ``extended/continuation.csv``
#: (:data:`stickslip.results.DIAGRAM_COLUMNS`) by the regime of the steady state the sweep
#: reached.
_KIND = {"stuck": (KIND_EQUILIBRIUM_SET, ""), "equilibrium": (KIND_EQUILIBRIUM, ""),
         "stick_slip": (KIND_PERIODIC, ORBIT_STICK_SLIP), "cycle": (KIND_PERIODIC, ORBIT_SLIP),
         "": ("unsettled", "")}


def extended_diagram(model: SimulationModel, continuation: Mapping[str, Any] | None,
                     u_top: float, step: float) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The extended model's diagram, in the columns of ``continuation.csv``, and its points:
    by path following (:func:`stickslip.continuation.bifurcation_diagram`, the friction
    states among the unknowns of the return maps, with the ``continuation`` settings of the
    identified model's diagram) where its orbits are periodic in the state; else, saying why,
    by quasi-static sweeps up to ``u_top`` in steps of ``step`` (:func:`sweep_diagram`)."""
    from ..continuation import ContinuationSettings, bifurcation_diagram

    params = model.params.with_lower_friction(model.steady_law())
    try:
        diagram = bifurcation_diagram(params, ContinuationSettings.from_mapping(continuation))
    except NotImplementedError as err:
        table, meta = sweep_diagram(model, u_top, step)
        meta["why_not_path_following"] = str(err)
        return table, meta
    pts = diagram.points
    E = {"u_c": pts["E"].get("u_c"), "omega_l": pts["E"].get("omega_l"),
         "type": pts["E"].get("type"), "method": "path following (shooting on the return "
         "maps with the friction states as unknowns)"}
    if E["u_c"] is None:
        E["absent_reason"] = pts["E"].get("absent_reason")
    return diagram.table, {
        "E": E, "model": model.params.name,
        "points": {k: {"u_c": pts[k].get("u_c"), "type": pts[k].get("type")} for k in "ABCD"},
        "friction_states": pts["friction_states"],
        "statistics": pts["statistics"], "notes": pts["notes"]}


def sweep_diagram(model: SimulationModel, u_max: float, step: float, u_min: float | None = None,
                  refine: int = 6) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The stable steady states of a model in ``u_c`` by quasi-static sweeps (up from rest at
    ``u_min``, down from ``u_max``), in the columns of ``continuation.csv``, and point E: the
    highest voltage of the up-sweep's stick-slip cycle, refined by ``refine`` bisections, each
    trial from the last cycle's state."""
    from ..continuation import steady_state

    law = model.steady_law()
    u_min = step if u_min is None else u_min
    grid = np.round(np.arange(u_min, u_max + 0.5 * step, step), 9)
    # A friction that varies with the angle repeats a cycle only to within its ripple (each
    # cycle starts at another angle): a steady state is one whose periods and maxima agree to
    # twice the ripple, or none would ever be reached.
    tol = max(1e-4, 2.0 * float(getattr(law, "ripple", 0.0)))
    opts = {"rtol": 1e-8, "atol": 1e-11, "tol": tol, "t_max": 1500.0, "sample_dt": 5e-3,
            "lower": law}
    rows, last_cycle = [], None
    for branch, voltages in (("sweep_up", grid), ("sweep_down", grid[::-1])):
        state = None
        for u in voltages:
            ss = steady_state(model.params, float(u), state, **opts)
            state = ss.final_state
            rows.append(_sweep_row(branch, ss))
            if branch == "sweep_up" and ss.regime == "stick_slip":
                last_cycle = ss
    table = pd.DataFrame(rows)
    E: dict[str, Any] = {"u_c": None, "type": "highest stick-slip cycle of the up-sweep",
                         "method": "quasi-static sweep and bisection"}
    if last_cycle is not None:
        lo, hi, good = last_cycle.u_c, last_cycle.u_c + step, last_cycle
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            trial = steady_state(model.params, mid, good.final_state, **opts)
            if trial.regime == "stick_slip":
                lo, good = mid, trial
            else:
                hi = mid
        row = _sweep_row("sweep_up", good)
        row["label"] = "E"
        table = pd.concat([table, pd.DataFrame([row])], ignore_index=True)
        E.update(u_c=float(lo), omega_l=float(good.omega_max), bracket=[float(lo), float(hi)])
    return table, {"E": E, "model": model.params.name}


def _sweep_row(branch: str, ss) -> dict[str, Any]:
    eq = ss.regime in ("stuck", "equilibrium")
    row = dict.fromkeys(DIAGRAM_COLUMNS, math.nan)
    kind, orbit = _KIND.get(ss.regime, (ss.regime, ""))
    row.update(branch=branch, kind=kind, orbit=orbit, u_c=float(ss.u_c),
               omega_max=float(ss.omega_mean if eq else ss.omega_max),
               omega_min=float(ss.omega_mean if eq else ss.omega_min),
               omega_eq=float(ss.omega_mean) if eq else math.nan, period=float(ss.period),
               stable=True, label="")
    return row
