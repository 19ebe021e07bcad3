"""The thresholds of the loader's plausibility checks: :class:`LoaderSettings` (the config's
``loader`` block, with ``u_range`` from its ``amplifier`` block)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["LoaderSettings"]


@dataclass(frozen=True, slots=True)
class LoaderSettings:
    """Thresholds of the loader's checks (one mapping in config: ``LoaderSettings.from_mapping``).

    Attributes
    ----------
    u_range : tuple of float
        ``(u_min, u_max)`` [V], the amplifier's input range; every ``u`` sample and every
        ``u_c`` must lie inside (inclusive). Required: it belongs to the set-up, not the format.
    gap_factor : float
        A sampling interval longer than ``gap_factor`` times the run's median interval is a gap
        (lost samples) [-]. Default 5: jitter and single dropped samples (2x) pass, a stall of
        the logger does not.
    min_duration_s : float
        Shortest accepted run [s] (``t[-1] - t[0]``). Default 1 s: catches empty and truncated
        files; a steady state needs far more, which is the analysis's business.
    min_samples : int
        Fewest accepted samples in a run. Default 100.
    u_c_tolerance : float
        Largest accepted difference [V] between a steady_state run's final voltage (median of
        ``u`` over the last ``final_fraction`` of its duration) and its ``u_c`` in
        ``runs.csv``; also the margin above ``|u_c|`` that counts as a spin-up voltage.
        Default 0.02 V: ``u`` is the commanded input, so it is exact up to DAC quantisation
        (12 bit over +-10 V is 5 mV) and formatting.
    final_fraction : float
        Fraction (0, 1] of a run's duration, at its end, over which the final voltage is taken.
    omega_max_plausible : float
        Largest plausible angular speed [rad/s] of either disc. Default 100 rad/s, about three
        times the fastest legitimate runs (~30 rad/s); angles in degrees exceed it as soon as
        the disc turns faster than 100 * pi/180 = 1.75 rad/s.
    speed_window_s : float
        Window [s] over which speeds are estimated for the degrees check (at least one sample
        interval). Default 0.02 s: a 1000 counts/rev encoder then adds at most
        2 pi/1000/0.02 = 0.3 rad/s of quantisation error, at any sample rate.
    check_degree_quantum : bool
        Also flag angles whose increments are multiples of 360/N degrees for an integer N while
        2 pi/N is not a whole number of counts (see ``docs/data-format.md``).
    max_file_mb : float
        Largest size [MB, 10^6 bytes] of a file of the condition folder as read: a log after
        decompression (a ``.gz`` file is read only up to the limit, never whole), a plain log,
        ``runs.csv`` or ``condition.yaml`` as stored. Default 200 MB, about four million
        samples of four columns (over a hundred times the shipped logs): the loader holds every
        log of a condition in memory at once, so a small ``.gz`` that expands to gigabytes is
        rejected before it is read, with this key to raise for logs that really are that long.
    allow_external_links : bool
        Accept files of the condition folder that are symbolic links resolving outside it
        (``condition.yaml``, ``runs.csv``, logs, or a linked sub-folder). Default false: such a
        file is not part of the folder that the checksum, the reruns and the read-only promise
        cover, and a link into another condition's folder counts one measurement in two
        conditions. Linking the whole condition folder (``data/raw/<id> -> elsewhere/<id>``)
        is always accepted. Set true for a store whose files are links to immutable content
        (a git-annex or DataLad dataset).
    """

    u_range: tuple[float, float]
    gap_factor: float = 5.0
    min_duration_s: float = 1.0
    min_samples: int = 100
    u_c_tolerance: float = 0.02
    final_fraction: float = 0.1
    omega_max_plausible: float = 100.0
    speed_window_s: float = 0.02
    check_degree_quantum: bool = True
    max_file_mb: float = 200.0
    allow_external_links: bool = False

    def __post_init__(self) -> None:
        try:
            lo, hi = (float(v) for v in self.u_range)
        except (TypeError, ValueError):
            raise ValueError(
                f"loader setting 'u_range' must be a pair [u_min, u_max] in V, got {self.u_range!r}"
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"loader setting 'u_range' must be finite with u_min < u_max, got [{lo}, {hi}]"
            )
        object.__setattr__(self, "u_range", (lo, hi))
        checks = {
            "gap_factor": (self.gap_factor, 1.0, "> 1"),
            "min_duration_s": (self.min_duration_s, 0.0, ">= 0"),
            "u_c_tolerance": (self.u_c_tolerance, 0.0, ">= 0"),
            "omega_max_plausible": (self.omega_max_plausible, 0.0, "> 0"),
            "speed_window_s": (self.speed_window_s, 0.0, "> 0"),
            "max_file_mb": (self.max_file_mb, 0.0, "> 0"),
        }
        for key, (value, bound, rule) in checks.items():
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            ok = ok and math.isfinite(value)
            ok = ok and (value >= bound if rule == ">= 0" else value > bound)
            if not ok:
                raise ValueError(f"loader setting {key!r} must be a number {rule}, got {value!r}")
        if not (isinstance(self.min_samples, int) and self.min_samples >= 2):
            raise ValueError(
                f"loader setting 'min_samples' must be an integer >= 2, got {self.min_samples!r}"
            )
        if not (isinstance(self.final_fraction, int | float) and 0 < self.final_fraction <= 1):
            raise ValueError(
                f"loader setting 'final_fraction' must be in (0, 1], got {self.final_fraction!r}"
            )
        for key in ("check_degree_quantum", "allow_external_links"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(
                    f"loader setting {key!r} must be true or false, got {getattr(self, key)!r}"
                )

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> LoaderSettings:
        """Build from a config mapping; unknown keys are an error (a typo would be ignored)."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(mapping) - set(names))
        if unknown:
            raise ValueError(f"unknown loader setting(s) {unknown}; expected names: {names}")
        if "u_range" not in mapping:
            raise ValueError("loader settings lack 'u_range' ([u_min, u_max] of the amplifier, V)")
        return cls(**dict(mapping))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (``u_range`` as a list), e.g. for Snakemake ``params``."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["u_range"] = list(self.u_range)
        return out
