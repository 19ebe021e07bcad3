"""What the simulation gets wrong: diagnose the identified model against the measurements,
name the physical cause, extend the model and measure the gain ([discrepancy]).

Observations
------------
Three blocks of equations, built from every run of a condition (:class:`Observations`):

``upper``   the weak form of the upper disc's equation of motion in each window where it slips
            (as in :mod:`stickslip.identify`, stage 1; ``k_m`` known carries the scale);
``lower``   the same for the lower disc;
``breakaway`` one row per measured break-away of the lower disc: the friction torque at the
            break-away, ``-s k_theta alpha(t_b)``, against the static level (one value per
            direction). An encoder shows the break-away only once the disc has moved a count,
            while the string winds on at ``omega_u``: read there, the torque would overshoot
            by an amount that grows with ``omega_u`` and so correlates with the stick time.
            The break-away time ``t_b`` is back-extrapolated from the first counts after it
            (the disc starts as ``c (t - t_b)^3``: :func:`observations.breakaway_time`); a
            nuisance term ``nu s omega_u`` takes string damping at rest.

The **nominal model** is eqs. (1)-(4) refitted in these equations (all of ``J_u, k_theta,
T_su, dT_su, b_u, db_u, J_A, T_cl, T_sl, b_l`` linear, ``omega_sl, delta_sl`` by variable
projection). The lower disc's and the break-away equations have no input, so their residual in
torque shrinks with the lower disc's whole parameter scale: they are fitted divided by
``k_theta`` (a residual in twist; :class:`Fitter`), or a model that frees the upper equation's
``k_theta`` a little (generic terms) would gain there for nothing. Each **candidate**
(:data:`CANDIDATES`: the candidates of the effect registry, :mod:`stickslip.effects`, where each
declares its columns, constraints, signature and extension) adds the terms its physics
predicts, with few parameters and in a general form, not the virtual set-up's exact formulas:

``position_friction``  the Coulomb-Stribeck torque times ``1 + sum_h a_h cos(h theta_l) + b_h
                       sin(h theta_l)`` (lower-disc angle; at break-away too), with as many
                       harmonics ``h = 1..H`` as the held-out gain supports (each higher order
                       must cut the held-out error by ``min_gain``), with one phase for all
                       runs or a phase per run (incremental encoders restart at 0 in each run:
                       ``angle_zero`` in ``condition.yaml``, or undeclared the form of the
                       larger held-out gain); a held-out run's own coefficients are fitted on
                       half of its stretches and predict the other half
``frictional_memory``  the Stribeck part sees the velocity through a first-order lag ``tau``
                       (in slip, and at break-away, where a short stick leaves the lagged
                       velocity above 0 and the static level below ``T_sl``); a friction lag
                       makes a loop only where the curve is steep, an inertia error (``J_A``
                       is refitted in every model) everywhere
``dwell_stiction``     the static level grows with the preceding stick time ``t_s``:
                       ``G (1 - exp(-t_s / tau_d))``
``thermal_drift``      friction drifts with the oil temperature, taken as the friction power
                       low-passed over the condition's timeline (``started_at``; pauses cool),
                       ``Theta``, normalised to mean 1: changes of ``b_l``, ``T_cl``, the
                       Stribeck velocity and the static level proportional to ``Theta``, or
                       to ``Theta`` and ``Theta^2`` where the held-out gain supports it
                       (friction nonlinear in the temperature)
``string_damping``     a torque ``c alpha_dot`` in both equations, with opposite signs
                       (its signature: ``c`` fitted in either equation alone is positive and
                       the two agree)

Decision
--------
Every model is fitted by weighted least squares (each block weighted by the nominal fit's RMS
residual in it) and scored by **cross-validation across runs**: runs are dealt into ``folds``
folds; each fold's runs are predicted by the model fitted on the others (linear and nonlinear
parameters refitted). The gain of a candidate over a base model is the relative drop of the
held-out sum of squares; its significance a one-sided Wilcoxon signed-rank test over the runs'
held-out sums (runs are close to independent; samples within a run are not, which is why
per-sample AIC/BIC is not used). A candidate is **significant** when ``p < alpha`` and the gain
exceeds ``min_gain``, and its signature holds. Forward selection: the most significant
candidate joins the model, the others are tested again against it (so a look-alike that only
mimics the first is not named too), up to ``max_causes``. Then a **generic** extension
(polynomial and rate terms of every measured signal in both equations and at break-away) tests
for structure that remains: the verdict is the selected names, ``["none"]`` when nothing is
significant, or ``["unexplained"]`` when no candidate but the generic terms are. With
``alpha = 0.001`` and at most about a dozen tests per condition the nominal false-alarm rate is
about 1 % per condition (Bonferroni); ``benchmarks/bench_discrepancy.py`` measures it.

What the data do not determine, and valid models
-------------------------------------------------
Parameters the identification marks ``undetermined`` in ``params.json`` (runs in one direction
only leave the upper disc's asymmetry ``dT_su, db_u`` open) are **held** at their values in
every fit of the stage: nominal refit, candidates, generic terms, held-out fits. The stage
finds further directions its own design does not determine and holds them too, saying so in
``discrepancy.json`` (``held``, ``identifiability``): a zero column, a singular value of the
column-scaled weighted design below :data:`SINGULAR_THRESHOLD` of the largest (the coefficient
held is the asymmetry or nuisance that takes part, else the largest share), and the Stribeck
shape ``omega_sl, delta_sl``: before its fit when the Stribeck drop is nil (within two standard
errors; the shape has nothing to shape), after it when a direction of it has a standard error
above :data:`SHAPE_SE_MAX` (in logarithms) or runs to its range's edge. (The nominal fit starts
the shape from the best of the identified one and a small grid, the other models from the
nominal fit's.) Every linear solve respects :func:`constraints` (the static intervals
contain 0, i.e. the forward and backward levels ``T_su +- dT_su``, ``b_u +- db_u`` are >= 0;
``T_sl, T_cl, b_l, c_theta, dwell_gain >= 0``; a ripple below 1; thermal changes that keep the
friction non-negative), by an exact inequality-constrained least-squares solve
(:func:`constrained_lstsq`), so every model handed to the simulator is physically valid as
fitted; one that still is not (an inertia or the stiffness <= 0) is not simulated, and the
document's ``simulations`` says why.

Where the unexplained lives
---------------------------
When the generic terms are significant (verdict ``unexplained``, or ``residual_structure``
after named causes), :func:`locate` (:mod:`.localization`) says which equation the structure
lives in, in which phase of the stick-slip cycle (voltage step, reversal, break-away, approach
to stick, stick, slip) and which measured signal it follows, and maps that to a part of the
rig to look at (motor and amplifier, string, brake and lower friction, encoders and sampling):
a hint, not a verdict, or the reason it cannot be decided (``location`` in
``discrepancy.json``).

Gain
----
The extended model (all of its parameters from the fit on every run) is simulated on the
steady-state runs' logged voltages and put through the experiment's own analysis
(:mod:`stickslip.experiment`), as is the identified nominal model: errors of the vibration-free
boundary, the co-existence voltages, ``omega_max``, ``omega_min`` and the period per run,
before and after. A **held-out prediction** does the same with both models fitted on the
identification runs only. The extended model's bifurcation diagram in ``u_c`` is computed by
path following (:mod:`stickslip.continuation`, its friction states among the unknowns of the
return maps, :func:`extended_diagram`); where its orbits are not periodic in the state
(position-dependent friction) by simulation (a quasi-static sweep up and down, and point E
refined by bisection), with the reason in ``extended_diagram.why_not_path_following``.

Modules
-------
``settings`` (:class:`DiscrepancySettings`), ``observations`` (the blocks of equations),
``candidates`` (models, design columns, constraints, extensions, from the registry),
``fitting`` (:class:`Fitter`: constrained variable projection, held parameters,
cross-validation), ``selection`` (held-out tests, forward selection, :func:`diagnose`),
``localization`` (:func:`locate`: where the unexplained lives), ``gain`` (the simulated
experiment and the extended diagram), ``evidence`` (what the figures show:
``discrepancy_evidence.csv``, ``discrepancy_timeseries.csv``), ``condition``
(:func:`analyse`, ``discrepancy.json``), ``pooling`` (across conditions: the named causes'
shared parameters tested for agreement and pooled, ``shared_parameters.json``). Nothing here
draws: the figures and the section are :mod:`stickslip.report.discrepancy`.
"""


from .candidates import (
    ACTS_IN,
    CANDIDATES,
    DESCRIPTIONS,
    EXTENSION_UNITS,
    NONE,
    UNEXPLAINED,
    Model,
    constraints,
    design,
    extension_parameters,
)
from .condition import ConditionDiscrepancy, analyse, run_condition, write_outputs
from .fitting import (
    PAPER_PARAMETERS,
    SHAPE_SE_MAX,
    SINGULAR_THRESHOLD,
    Fit,
    Fitter,
    cluster_covariance,
    constrained_lstsq,
    lstsq_per_run,
    lstsq_scaled,
)
from .gain import (
    SimulationModel,
    diagram_errors,
    extended_diagram,
    simulate_runs,
    simulated_experiment,
    simulation_model,
    sweep_diagram,
    valid_model,
)
from .localization import PHASES, SIGNALS, Location, classify_phases, locate
from .observations import BLOCKS, Observations, observations
from .selection import Diagnosis, Test, diagnose, held_entries, undetermined_parameters
from .settings import DiscrepancySettings

__all__ = [
    "ACTS_IN", "BLOCKS", "CANDIDATES", "DESCRIPTIONS", "EXTENSION_UNITS", "NONE",
    "PAPER_PARAMETERS", "PHASES", "SHAPE_SE_MAX", "SIGNALS", "SINGULAR_THRESHOLD",
    "UNEXPLAINED", "ConditionDiscrepancy", "Diagnosis", "DiscrepancySettings", "Fit", "Fitter",
    "Location", "Model", "Observations", "SimulationModel", "Test", "analyse",
    "classify_phases", "cluster_covariance", "constrained_lstsq", "constraints", "design",
    "diagnose", "diagram_errors", "extended_diagram", "extension_parameters", "held_entries",
    "locate", "lstsq_per_run", "lstsq_scaled", "observations", "run_condition",
    "simulate_runs", "simulated_experiment", "simulation_model", "sweep_diagram",
    "undetermined_parameters", "valid_model", "write_outputs",
]
