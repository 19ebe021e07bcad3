"""Physical effects the paper's model lacks, each declared once (:class:`Effect`): its
parameters with units and defaults, the virtual set-up's form of it (:mod:`stickslip.rig`)
and, for a friction effect, the discrepancy stage's candidate (:mod:`stickslip.discrepancy`:
design columns, nonlinear parameter, constraints, signature, extension and how that becomes an
extended model). One module per effect holds its physics; :data:`REGISTRY` lists them in the
order they are reported.

Adding an effect: write a module with a subclass of :class:`Effect`, add an instance to
:data:`REGISTRY`, and give the fields it sets to :class:`stickslip.model.ExtendedStribeck`
(and the kernel's slots of the same names); ``tests/test_effects.py`` checks the declaration.
"""

from .base import (
    PER_RUN_SEPARATOR,
    Constraint,
    Effect,
    EffectParameter,
    NonlinearParameter,
    per_run_name,
    run_of_name,
)
from .dwell_stiction import DwellStiction
from .frictional_memory import FrictionalMemory
from .motor_lag import MotorLag
from .position_friction import RIPPLE_BOUND, PositionFriction
from .quadratic_drag import QuadraticDrag
from .string_damping import StringDamping
from .thermal_drift import ThermalDrift

#: The effects, in the order they are reported (the candidates' order in every result file).
REGISTRY: dict[str, Effect] = {e.name: e for e in (
    PositionFriction(), FrictionalMemory(), DwellStiction(), ThermalDrift(), StringDamping(),
    MotorLag(), QuadraticDrag())}


def candidates() -> tuple[Effect, ...]:
    """The effects the diagnosis tests, in :data:`REGISTRY` order."""
    return tuple(e for e in REGISTRY.values() if e.candidate)


__all__ = [
    "PER_RUN_SEPARATOR", "REGISTRY", "RIPPLE_BOUND", "Constraint", "DwellStiction", "Effect",
    "EffectParameter", "FrictionalMemory", "MotorLag", "NonlinearParameter", "PositionFriction",
    "QuadraticDrag", "StringDamping", "ThermalDrift", "candidates", "per_run_name",
    "run_of_name",
]
