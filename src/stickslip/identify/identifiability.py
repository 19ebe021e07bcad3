"""Which parameters the data determine, and what is held where they do not (identification's
stages 1 and 2 use it; the held parameters are :class:`Undetermined`).

A least-squares fit always returns numbers, also for parameters that no equation constrains:
``numpy.linalg.lstsq`` then splits a combination it does know between them (runs in one
direction only give ``T_su = dT_su``, each half of the forward level), and a damped
Gauss-Newton step leaves them where they started, with a small standard error from a
pseudo-inverse. Neither is an estimate. This module finds such parameters before and after the
fit and holds them at a documented value, so that nothing downstream receives a guess
presented as a measurement.

**Criterion.** The design (or Jacobian) ``A`` is scaled to unit column norms, so that
parameters of different units compare; a direction ``v`` of parameter space whose singular
value is below :data:`RANK_TOLERANCE` times the largest is *not determined*: moving the
parameters along ``v`` changes no equation by more than rounding and quantisation do. A
parameter that enters no equation at all (a zero column) is the extreme case. Directions that
are determined but poorly (large standard errors) are *not* held: they are reported with
their intervals and flagged by the fit.

**Resolution.** Each undetermined direction is removed by holding one parameter it involves:
among the parameters with a documented value to hold (:data:`DEFAULTS`, or a value the user
gives), the one with the largest component in the direction; the analysis is then repeated
without it. A direction that involves no such parameter cannot be resolved: the condition(s)
involved cannot be identified from these data, and the caller says so.

The defaults are physical neutral values: an upper disc whose friction is the same in both
directions (``dT_su = db_u = 0``), and for a lower disc without a measurable Stribeck drop the
shape of Table 1 (immaterial then: the drop it would shape is nil).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..model import NOMINAL

FloatArray = npt.NDArray[np.float64]

#: Singular values of the column-scaled design below this fraction of the largest mark a
#: direction the data do not determine. Exact collinearity (runs in one direction) gives about
#: 1e-16; the weakest real combinations of the shipped data about 1e-4.
RANK_TOLERANCE = 1e-8

#: Smallest component (of a unit null vector) that counts as a parameter being involved.
INVOLVED = 0.05

#: Values held for parameters the data do not determine: name -> (value, why this value).
DEFAULTS: dict[str, tuple[float, str]] = {
    "dT_su": (0.0, "default: symmetric dry friction of the upper disc"),
    "db_u": (0.0, "default: symmetric viscous friction of the upper disc"),
    "omega_sl": (NOMINAL.omega_sl, "default: Table 1's Stribeck velocity (immaterial "
                 "without a Stribeck drop)"),
    "delta_sl": (NOMINAL.delta_sl, "default: Table 1's Stribeck shape (immaterial without a "
                 "Stribeck drop)"),
}


@dataclass(frozen=True, slots=True)
class Undetermined:
    """A parameter the data do not determine: held at ``value`` (``held_at`` says where the
    value comes from, :func:`held_value`), for ``reason``."""

    value: float
    held_at: str
    reason: str


@dataclass(frozen=True, slots=True)
class Direction:
    """A direction of parameter space the data do not determine.

    ``components``: label -> component of the unit vector (in column-scaled units), the
    involved labels only; ``ratio``: its singular value over the largest.
    """

    components: dict[Hashable, float]
    ratio: float

    def text(self, name: Callable[[Hashable], str] = str) -> str:
        """``"0.707 T_su + 0.707 dT_su"``, largest components first."""
        terms = sorted(self.components.items(), key=lambda kv: -abs(kv[1]))
        out = ""
        for i, (label, c) in enumerate(terms):
            sign = "-" if c < 0 else ("+" if i else "")
            out += f"{' ' if i else ''}{sign}{' ' if i else ''}{abs(c):.3g} {name(label)}"
        return out


@dataclass(frozen=True, slots=True)
class Resolution:
    """What :func:`resolve` found: the labels to hold (each with the direction that made it
    necessary) and the directions no holdable label could remove."""

    held: dict[Hashable, Direction]
    unresolved: list[Direction]

    @property
    def ok(self) -> bool:
        return not self.unresolved


def null_directions(A: FloatArray, labels: Sequence[Hashable],
                    rtol: float = RANK_TOLERANCE) -> list[Direction]:
    """The directions of the column-scaled ``A`` with singular values below ``rtol`` times the
    largest (zero columns included), weakest last."""
    A = np.asarray(A, dtype=float)
    n = A.shape[1]
    if n == 0:
        return []
    scale = np.linalg.norm(A, axis=0)
    out = [Direction({labels[k]: 1.0}, 0.0) for k in np.flatnonzero(scale == 0)]
    live = np.flatnonzero(scale > 0)
    if live.size == 0:
        return out
    As = A[:, live] / scale[live]
    # Vt complete (n x n) without the m x m U of a tall matrix.
    _, s, Vt = np.linalg.svd(As, full_matrices=As.shape[0] < As.shape[1])
    s_full = np.zeros(live.size)
    s_full[: s.size] = s
    top = float(s_full[0]) if s_full.size else 0.0
    for k in np.argsort(-s_full):
        ratio = float(s_full[k]) / top if top > 0 else 0.0
        if ratio >= rtol:
            continue
        v = Vt[k]
        comp = {labels[live[i]]: float(v[i]) for i in np.flatnonzero(np.abs(v) >= INVOLVED)}
        out.append(Direction(comp, ratio))
    return out


def resolve(A: FloatArray, labels: Sequence[Hashable], holdable: Callable[[Hashable], bool],
            rtol: float = RANK_TOLERANCE) -> Resolution:
    """Which labels to hold so that the remaining columns of ``A`` are all determined
    (module docstring, "Resolution")."""
    cols = list(range(len(labels)))
    held: dict[Hashable, Direction] = {}
    unresolved: list[Direction] = []
    while cols:
        dirs = null_directions(A[:, cols], [labels[k] for k in cols], rtol)
        dirs = [d for d in dirs if d not in unresolved]
        if not dirs:
            break
        d = dirs[-1]
        options = [lab for lab in d.components if holdable(lab)]
        if not options:
            unresolved.append(d)
            # Nothing to hold here: drop the involved columns from further analysis, so the
            # remaining directions are still examined.
            cols = [k for k in cols if labels[k] not in d.components]
            continue
        pick = max(options, key=lambda lab: abs(d.components[lab]))
        held[pick] = d
        cols = [k for k in cols if labels[k] != pick]
    return Resolution(held, unresolved)


def held_value(name: str, given: Mapping[str, float] | None = None) -> tuple[float, str]:
    """The value to hold an undetermined parameter at, and where it comes from: the user's
    (``given``: config ``identification.defaults`` or a condition's ``defaults``), else
    :data:`DEFAULTS`."""
    if given and name in given:
        return float(given[name]), "given by the user (identification.defaults)"
    value, why = DEFAULTS[name]
    return value, why


def holdable(name: str, given: Mapping[str, float] | None = None) -> bool:
    """Whether an undetermined ``name`` can be held (a default or a user's value exists)."""
    return name in DEFAULTS or bool(given and name in given)
