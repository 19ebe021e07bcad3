"""Friction variants (Section 4.3 of the paper, Figs. 10-11): a parameter set with the friction
at its lower disc changed and the rest of the model kept."""

from __future__ import annotations

from collections.abc import Mapping

from ..model import Parameters

#: Parameters of the lower disc's friction law (eq. 4) that a friction variant may override.
LOWER_FRICTION_KEYS = ("T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")


def friction_variant(base: Parameters, overrides: Mapping[str, float], name: str) -> Parameters:
    """``base`` with its lower-disc friction (eq. 4) changed by ``overrides`` (Section 4.3).

    Only :data:`LOWER_FRICTION_KEYS` may be overridden: the variants of Figs. 10-11 change the
    friction at the lower disc and nothing else.
    """
    bad = set(overrides) - set(LOWER_FRICTION_KEYS)
    if bad:
        raise ValueError(f"friction variant {name!r}: {sorted(bad)} are not lower-friction "
                         f"parameters; allowed: {list(LOWER_FRICTION_KEYS)}")
    return base.replace(**{k: float(v) for k, v in overrides.items()}, name=name)
