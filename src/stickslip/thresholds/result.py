"""The result of :func:`stickslip.thresholds.compute_thresholds`: :class:`Thresholds`, every
threshold of Section 4.1 and Appendix A for one parameter set, and its JSON form
(:meth:`Thresholds.to_dict`, the file ``thresholds.json``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model import Parameters
from .equilibria import Uniqueness
from .intervals import StabilityIntervals
from .quantities import Quantity, json_number

#: The thresholds of :class:`Thresholds` that are a :class:`Quantity`, in the order of
#: ``thresholds.json``.
QUANTITY_FIELDS = (
    "u_E",
    "omega_1",
    "omega_2",
    "u_1",
    "u_2",
    "T_cl_omega_1",
    "T_cl_omega_2",
    "omega_h1",
    "omega_h2",
    "u_h1",
    "u_h2",
    "omega_g1",
    "omega_g2",
    "u_g1",
    "u_g2",
    "d_1",
    "d_2",
    "d_3",
    "d_min",
)


@dataclass(frozen=True, slots=True)
class Thresholds:
    """All thresholds of Section 4.1 and Appendix A for one parameter set.

    Every velocity is in rad/s, every voltage in V, every torque in N m, every damping in
    N m s/rad; an absent point has ``value is None`` and an ``absent_reason``.
    ``T_cl_omega_1 = T_cl(omega_1)`` and ``T_cl_omega_2 = T_cl(omega_2)`` are the local extrema
    of the lower friction curve that decide between Figs. 7a and 7c. ``omega_scan`` is the scanned
    velocity range ``(omega_lo, omega_hi)`` (see :mod:`stickslip.thresholds`).
    """

    params: Parameters
    friction_type: str
    friction_type_description: str
    u_E: Quantity
    omega_1: Quantity
    omega_2: Quantity
    u_1: Quantity
    u_2: Quantity
    T_cl_omega_1: Quantity
    T_cl_omega_2: Quantity
    omega_h1: Quantity
    omega_h2: Quantity
    u_h1: Quantity
    u_h2: Quantity
    omega_g1: Quantity
    omega_g2: Quantity
    u_g1: Quantity
    u_g2: Quantity
    d_1: Quantity
    d_2: Quantity
    d_3: Quantity
    d_min: Quantity
    uniqueness: Uniqueness
    intervals: StabilityIntervals
    omega_scan: tuple[float, float]
    notes: tuple[str, ...]

    def to_dict(self) -> dict[str, object]:
        """JSON-serialisable dict (``json.dumps(..., allow_nan=False)`` works).

        ``{"parameter_set", "parameters", "friction_type", <each threshold>: {value, unit,
        description[, absent_reason]}, "uniqueness", "intervals", "omega_scan", "notes",
        "conventions"}``; infinite interval ends are the string ``"inf"``.
        """
        out: dict[str, object] = {
            "parameter_set": self.params.name,
            "parameters": self.params.to_dict(),
            "friction_type": {
                "value": self.friction_type,
                "description": self.friction_type_description,
            },
        }
        for key in QUANTITY_FIELDS:
            out[key] = getattr(self, key).to_dict()
        out["uniqueness"] = {
            "holds": bool(self.uniqueness.holds),
            "margin": {
                "value": json_number(self.uniqueness.margin),
                "unit": "N m s/rad",
                "description": "min over omega > 0 of b_u + Delta b_u + dT_cl/domega; the "
                "equilibrium of (6) is unique per u_c if >= 0 (condition after eq. 7)",
            },
            "omega_worst": {
                "value": json_number(self.uniqueness.omega_worst),
                "unit": "rad/s",
                "description": "velocity at which the margin is attained",
            },
        }
        out["intervals"] = self.intervals.to_dict()
        out["omega_scan"] = {
            "value": [json_number(v) for v in self.omega_scan],
            "unit": "rad/s",
            "description": "scanned velocity range (omega_lo stands for 0+; beyond omega_hi "
            "the curve is monotone and brackets are extended by doubling)",
        }
        out["notes"] = list(self.notes)
        out["conventions"] = {
            "infinity": 'unbounded interval ends are the string "inf"',
            "absent": "value null with an absent_reason",
            "intervals": "[low, high] pairs in V; end points are thresholds, open or closed "
            "not distinguished",
        }
        return out
