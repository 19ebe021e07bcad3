"""A threshold with its unit (:class:`Quantity`), voltage intervals, and numbers as JSON.

The vocabulary of ``thresholds.json`` shared by the modules of :mod:`stickslip.thresholds`: a
point that does not exist has ``value`` None and an ``absent_reason`` (:func:`absent`); interval
ends may be infinite, written ``"inf"`` in JSON (:func:`json_number`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Interval = tuple[float, float]
Intervals = tuple[Interval, ...]

INF = math.inf


def json_number(x: float | None) -> float | str | None:
    """``x`` for JSON: None for None or NaN, ``"inf"``/``"-inf"`` for infinities."""
    if x is None:
        return None
    x = float(x)
    if math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


@dataclass(frozen=True, slots=True)
class Quantity:
    """A threshold with its unit; ``value is None`` when it does not exist (``absent_reason``)."""

    value: float | None
    unit: str
    description: str
    absent_reason: str | None = None

    @property
    def present(self) -> bool:
        return self.value is not None

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {
            "value": json_number(self.value),
            "unit": self.unit,
            "description": self.description,
        }
        if self.absent_reason is not None:
            out["absent_reason"] = self.absent_reason
        return out


def absent(unit: str, description: str, reason: str) -> Quantity:
    """A :class:`Quantity` that does not exist, and why."""
    return Quantity(None, unit, description, reason)
