"""The identification's settings and the names of the parameters it fits (config block
``identification``; the procedure: :mod:`stickslip.identify`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

#: The parameters of the upper disc's equation of motion (the string's stiffness included), of
#: the lower disc's, and both (the order of the joint parameter vector).
UPPER_NAMES = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u")
LOWER_NAMES = ("J_A", "T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")
FIT_NAMES = UPPER_NAMES + LOWER_NAMES
#: The Stribeck shape: held together, since one of the pair alone is not determined where
#: the drop it shapes is not.
STRIBECK_SHAPE = ("omega_sl", "delta_sl")
#: Parameters shared by all conditions by default (upper disc, string, inertias).
DEFAULT_SHARED = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u", "J_A")
#: Lower and upper bounds of the fitted parameters (physical: no negative friction, inertia or
#: stiffness; a Stribeck exponent within the range the fit can resolve).
LOWER_BOUNDS = {"J_u": 1e-6, "k_theta": 1e-6, "T_su": 0.0, "dT_su": -np.inf, "b_u": 0.0,
                "db_u": -np.inf, "J_A": 1e-6, "T_sl": 0.0, "T_cl": 0.0, "omega_sl": 1e-3,
                "delta_sl": 0.3, "b_l": 0.0}
UPPER_BOUNDS = {"delta_sl": 8.0}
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
    ``max_iterations``, ``step_tolerance``, ``resolution_tolerance``, ``min_decrease``,
    ``min_relative_decrease``, ``stall_iterations``: when stage 2's Levenberg-Marquardt
    iteration stops (:mod:`stickslip.identify.output_error`, "Stopping"): converged once the
    full Gauss-Newton step is below ``step_tolerance`` standard errors, or, with central
    differences, below ``resolution_tolerance``; given up after ``stall_iterations`` accepted
    steps in a row each decrease chi^2 (twice the cost over the residual variance) by less
    than ``2 min_decrease``, or the cost by less than ``min_relative_decrease`` of itself, and
    by less than half of what the Gauss-Newton step promised, or after ``max_iterations``;
    ``poorly_determined``: relative standard error above which a parameter is flagged;
    ``seed``: of the bootstrap; ``defaults``: values at which to hold parameters the data do not
    determine, overriding :data:`stickslip.identify.identifiability.DEFAULTS` (e.g. a known
    asymmetry).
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
    max_iterations: int = 40
    step_tolerance: float = 0.05
    resolution_tolerance: float = 1.0
    min_decrease: float = 0.5
    min_relative_decrease: float = 1e-4
    stall_iterations: int = 3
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
