"""The experiment's settings: windows and multiples of the sensing resolution (config block
``experiment``; how each is used: :mod:`stickslip.experiment`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class ExperimentSettings:
    """Windows and multiples of the sensing resolution used by the analysis.

    See :mod:`stickslip.experiment` for how each is used.

    Attributes
    ----------
    velocity_window_s : float
        Window of the velocity estimate [s]; sets the velocity resolution ``dw ~ 3.9 q / W``.
        Default 0.4 s: below 1/10 of the set-up's 4.6 s torsional period, where the cubic fit's
        bias at a peak is 5e-5 relative, and long enough for ``dw`` = 0.03 rad/s with a
        2000 counts/rev encoder.
    rest_window_s : float
        Shortest stick phase resolved [s]; at rest = within one count over this window.
        Default 0.2 s.
    u_step_tolerance : float
        Smallest change of ``u`` that counts as a change [V] (widened to 6 times the noise of a
        measured ``u``). Default 0.02 V, the loader's ``u_c_tolerance``.
    amplitude_factor : float
        Peak-to-peak amplitude of a cycle, in units of ``dw`` [-]; half of it is the band of a
        constant velocity. Default 2: above any quantisation artefact (at most ``+-dw``).
    tolerance_factor : float
        Cycles agree when their maxima and minima differ by at most this many ``dw`` and their
        periods by this many time resolutions [-]. Default 2 (two estimates, each within one
        resolution of the truth).
    max_scatter : float
        Largest scatter of a steady state on a noisy rig [-]: of a limit cycle's maxima, minima
        and periods relative to its amplitude and period, of a constant velocity relative to the
        speed. Default 0.1.
    min_cycles : int
        Fewest agreeing complete cycles of a periodic steady state. Default 2: a stick phase
        resets the lower disc, so stick-slip cycles agree from the first complete one on (one
        stick-slip cycle that ends in the state it starts from also counts; procedure, step 6).
    min_steady_periods : float
        A constant velocity must hold for this many periods of the oscillation seen before [-].
        Default 2.
    min_steady_s : float
        ... and at least this long [s]. Default 5 s, about one torsional period of the set-up.
    decay_level : float
        Two-sided significance level of the decay fit's tests [-]: a decay rate, a limit
        amplitude or a change of the decay counts when it differs from 0 by more than the
        Student-t quantile of this level (for the fit's degrees of freedom) times its standard
        error. Default 0.0027, i.e. 3 standard errors for many extrema.
    min_decay_extrema : int
        Fewest extrema (maxima and minima) of a decay fit. Default 6 (three periods): the fit
        with a limit amplitude has 4 parameters, so 2 degrees of freedom remain.
    """

    velocity_window_s: float = 0.4
    rest_window_s: float = 0.2
    u_step_tolerance: float = 0.02
    amplitude_factor: float = 2.0
    tolerance_factor: float = 2.0
    max_scatter: float = 0.1
    min_cycles: int = 2
    min_steady_periods: float = 2.0
    min_steady_s: float = 5.0
    decay_level: float = 0.0027
    min_decay_extrema: int = 6

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("min_cycles", "min_decay_extrema"):
                least = 1 if f.name == "min_cycles" else 5
                if isinstance(value, bool) or not isinstance(value, int) or value < least:
                    raise ValueError(f"experiment setting {f.name!r} must be an integer >= "
                                     f"{least}, got {value!r}")
            elif f.name == "decay_level":
                if isinstance(value, bool) or not isinstance(value, int | float) or not (
                        0.0 < value < 1.0):
                    raise ValueError(
                        f"experiment setting 'decay_level' must be in (0, 1), got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, int | float) or not (
                    math.isfinite(value) and value > 0):
                raise ValueError(
                    f"experiment setting {f.name!r} must be a number > 0, got {value!r}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> ExperimentSettings:
        """From the config's ``experiment`` block; its figure options are not settings."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in dict(mapping or {}).items() if k in names})

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)
