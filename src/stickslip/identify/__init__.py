"""Identification of the model's parameters from measured logs (the paper's §3 and §5.2).

Two stages, both by nonlinear least squares:

1. **Equation error in weak form.** The equations of motion (1) are multiplied by smooth test
   functions ``phi`` supported inside slip phases and integrated by parts twice, so that
   accelerations and velocities never have to be estimated from the quantised encoder angles::

       int J w' phi dt = J int theta phi'' dt,        int b w phi dt = -b int theta phi' dt

   (``phi = (1 - s^2)^3`` on windows of ``window_s``, so ``phi`` and ``phi'`` vanish at the ends).
   Upper disc, each window where it slips in direction ``s``::

       J_u I[theta_u phi''] - k_theta I[alpha phi] + (s T_su + dT_su) I[phi]
           - (b_u + s db_u) I[theta_u phi'] = k_m I[u phi]

   lower disc, each window where it slips::

       J_A I[theta_l phi''] + k_theta I[alpha phi] + s T_cl I[phi]
           + s (T_sl - T_cl) I[exp(-|w_l/omega_sl|^delta_sl) phi] - b_l I[theta_l phi'] = 0

   Everything but ``omega_sl, delta_sl`` enters linearly: separable least squares (variable
   projection), the linear part solved exactly for each ``(omega_sl, delta_sl)``. Only the
   Stribeck term needs a velocity, taken from a Savitzky-Golay fit of ``theta_l`` within the
   slip phase (never across a stick boundary). Windows never straddle a stick boundary.
   This was chosen over the classical route (Savitzky-Golay velocities and accelerations in the
   equations of motion) by a test on rig data with known truth
   (``tests/test_identify.py::test_weak_form_beats_differentiation``): differentiating
   quantised angles twice biases the inertias and the viscous terms.

2. **Output error by multiple shooting.** The model is simulated exactly (``stickslip.simulate``)
   over short segments that start from measured states: one segment per slip phase of the
   lower disc, started shortly before the measured break-away while the disc still sticks (so
   the simulated break-away, governed by ``T_sl``, is compared with the measured one), and
   windows of ``horizon_s`` in runs without stick. The residuals are the simulated minus the
   measured angles of both discs. Single shooting over whole stick-slip records would face a
   cost surface with a local minimum per cycle; segments keep it smooth.

Parameters that are physically the same in all conditions (``shared``: by default the upper
disc, the string and the inertias) are estimated jointly over all conditions; the lower-disc
friction per condition. Torques and inertias are identifiable only up to a common scale from
motion data: the scale comes from ``known`` (e.g. ``k_m`` from the motor's datasheet), whose
parameters are held fixed.

Uncertainty: the residuals are coloured (a segment's residuals are strongly correlated), so the
Jacobian covariance ``s^2 (J^T J)^-1`` understates the errors. It is checked with a block
bootstrap over segments (each replicate resamples whole segments, per condition, and takes one
Gauss-Newton step from the optimum on the resampled residuals and Jacobian rows); the larger of
the two standard errors is reported, with normal 95 % intervals. Parameters whose relative
standard error exceeds ``poorly_determined`` or whose correlation with another exceeds 0.95 are
flagged.

The subpackage, by concept:

=========================  ==================================================================
``settings``               :class:`IdentificationSettings`, the parameters fitted, bounds
``prepare``                a run prepared (:class:`Prepared`: quanta, stick masks, velocities)
``screening``              whether a condition can support the fit; the consistency test of
                           the shared parameters
``equation_error``         stage 1 (the weak form itself: :mod:`stickslip.weakform`)
``output_error``           stage 2: segments, the simulator, Levenberg-Marquardt
``identifiability``        which parameters the data determine; what is held where not
``results``                :class:`IdentificationResult`, :class:`Identification`, the
                           documents and the friction samples
``joint``                  :func:`identify`: screening, grouping, both stages
=========================  ==================================================================
"""

from .equation_error import EquationErrorFit, fit_equation_error
from .identifiability import DEFAULTS, Undetermined
from .joint import identify
from .output_error import Segment, fit_output_error, make_segments, simulate_segment
from .prepare import Prepared, prepare_run
from .results import (
    FRICTION_SAMPLE_COLUMNS,
    Identification,
    IdentificationResult,
    friction_fit_table,
    result_document,
)
from .screening import Screening, consistency, screen_condition
from .settings import (
    DEFAULT_SHARED,
    FIT_NAMES,
    LOWER_NAMES,
    UPPER_NAMES,
    IdentificationSettings,
)

__all__ = [
    "DEFAULTS",
    "DEFAULT_SHARED",
    "FIT_NAMES",
    "FRICTION_SAMPLE_COLUMNS",
    "LOWER_NAMES",
    "UPPER_NAMES",
    "EquationErrorFit",
    "Identification",
    "IdentificationResult",
    "IdentificationSettings",
    "Prepared",
    "Screening",
    "Segment",
    "Undetermined",
    "consistency",
    "fit_equation_error",
    "fit_output_error",
    "friction_fit_table",
    "identify",
    "make_segments",
    "prepare_run",
    "result_document",
    "screen_condition",
    "simulate_segment",
]
