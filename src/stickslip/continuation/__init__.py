"""Numerical bifurcation analysis of model (1)-(4) in the constant input voltage ``u_c``
(Sections 4.2 and 4.3 of Mihajlovic et al. 2006, Figs. 9-11): equilibria, periodic orbits by
shooting and pseudo-arclength path following through the non-smooth bifurcations, Floquet
multipliers, the labelled points A-E.

Every orbit is a fixed point of a return map of the exact event-driven simulator on the section
``Sigma`` at the minimum of ``omega_l``: a stick-slip orbit of the one-dimensional map from one
break-away of the lower disc to the next, a slip orbit of the two-dimensional Poincare map. The
branches of these fixed points are followed in ``u_c`` through the folds and the grazing orbits
(touching ``omega_l = 0``), where the two families meet; the Floquet multipliers are the
eigenvalues of the maps' Jacobians, which include the saltation at every mode switch. A lower
friction law with internal states that act (a memory's lagged velocity, a dwell-time rise:
``periodic_states()`` of :class:`stickslip.model.ExtendedStribeck`) adds them to the unknowns
of both maps and to the linearisation of the equilibria; a law whose orbits cannot be periodic
in the state (friction depending on the angle) raises ``NotImplementedError``.

Modules, in the order a diagram is made:

- :mod:`~stickslip.continuation.settings` -- :class:`ContinuationSettings` (range, resolution,
  tolerances; the config block ``continuation``);
- :mod:`~stickslip.continuation.variants` -- :func:`friction_variant` (Section 4.3);
- :mod:`~stickslip.continuation.maps` -- the section, the break-away map and the Poincare map,
  their fixed-point equations and Floquet multipliers; :func:`section_state`;
- :mod:`~stickslip.continuation.following` -- the path follower: predictor, corrector, step
  control, branch end detection;
- :mod:`~stickslip.continuation.starts` -- the first orbits of a branch (Hopf point, seed,
  grazing orbit);
- :mod:`~stickslip.continuation.branches` -- every periodic branch of a parameter set, their
  turning points (D, E);
- :mod:`~stickslip.continuation.diagram` -- equilibria and Hopf points (:func:`hopf_points`),
  the labelled points, :class:`Diagram`, :func:`bifurcation_diagram`, the files
  ``continuation.csv`` and ``points.json`` (:meth:`Diagram.write`, :func:`load_diagram`),
  :func:`run_continuation`;
- :mod:`~stickslip.continuation.sweeps` -- brute force: steady states of long simulations
  (:func:`steady_state`, :func:`brute_force_sweep`, :func:`brute_force_fold`), the cross-check.

Nothing here draws: the figures (Figs. 9-12) are :mod:`stickslip.report.diagrams`, the report's
section :mod:`stickslip.report.continuation`; both read the files. The words of the files
(columns, units, kinds of branch and of orbit) are :mod:`stickslip.results`'.
"""

from .diagram import Diagram, bifurcation_diagram, hopf_points, load_diagram, run_continuation
from .maps import section_state
from .settings import NOT_SETTINGS, ContinuationSettings
from .sweeps import SimulatedSteadyState, brute_force_fold, brute_force_sweep, steady_state
from .variants import LOWER_FRICTION_KEYS, friction_variant

__all__ = [
    "LOWER_FRICTION_KEYS", "NOT_SETTINGS", "ContinuationSettings", "Diagram",
    "SimulatedSteadyState", "bifurcation_diagram", "brute_force_fold", "brute_force_sweep",
    "friction_variant", "hopf_points", "load_diagram", "run_continuation", "section_state",
    "steady_state",
]
