"""The loaded objects: a condition's metadata (:class:`ConditionInfo`, from
``condition.yaml``), its runs (:class:`Run`, a row of ``runs.csv`` and its samples) and the
validated :class:`Condition`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from .vocabulary import ANGLE_ZEROS, LOG_COLUMNS, PURPOSES, STARTS

FloatArray = npt.NDArray[np.float64]

__all__ = ["Condition", "ConditionInfo", "Run"]


@dataclass(frozen=True, slots=True)
class ConditionInfo:
    """Metadata of one condition, from ``condition.yaml``.

    Attributes
    ----------
    id : str
        The condition's name; equals its folder's name.
    normal_force_N : float
        Normal force applied at the brake [N] (> 0).
    temperature_C : tuple of float
        Laboratory temperature band ``(low, high)`` [degC], ``low <= high``.
    lubricant : str
        E.g. ``"ondina oil 68"``; ``"none"`` for a dry contact.
    known : dict of str to float
        Model parameters fixed by other means, in the units of :data:`stickslip.model.UNITS`
        (e.g. ``{"k_m": 4.3228}`` from the motor's datasheet). Motion data determine torques
        and inertias only up to one common factor, so at least one scale-carrying parameter.
    notes : str
        Free text.
    angle_zero : str or None
        Where the runs' angles are counted from (``ANGLE_ZEROS``): ``"per_run"``, each run
        from a zero of its own (incremental encoders reset at each run), ``"shared"``, one
        zero for every run; None when not declared.
    path : pathlib.Path or None
        The condition folder it was read from (None when built in memory).
    extra : dict
        Further keys of ``condition.yaml``, unchanged.
    """

    id: str
    normal_force_N: float
    temperature_C: tuple[float, float]
    lubricant: str
    known: dict[str, float]
    notes: str = ""
    angle_zero: str | None = None
    path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.angle_zero is not None and self.angle_zero not in ANGLE_ZEROS:
            raise ValueError(f"angle_zero must be one of {ANGLE_ZEROS} or None, got "
                             f"{self.angle_zero!r}")


def _frozen_array(values: npt.ArrayLike, name: str) -> FloatArray:
    arr = np.array(values, dtype=np.float64, copy=True)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class Run:
    """One recorded run: its row of ``runs.csv`` and its samples (read-only arrays).

    Attributes
    ----------
    run : str
        Run id (unique within the condition).
    file : str
        Path of the log relative to the condition folder, ``/``-separated.
    purpose : {"identification", "steady_state"}
    start : {"rest", "spun_up"}
        Initial state: from rest, or after a spin-up at a high voltage recorded in the log.
    t, u, theta_u, theta_l : numpy.ndarray
        Time [s], input voltage [V], upper- and lower-disc angles [rad] (continuous).
    u_c : float or None
        Final constant voltage [V] of a steady_state run; None for identification runs.
    order : int
        Position in the recorded order, 1-based (= the data row of ``runs.csv``); 0 when the
        run was built in memory and not read from a folder.
    started_at : str or None
        ISO 8601 clock time of the start, when known.
    channels : dict of str to numpy.ndarray
        Further numeric columns of the log (e.g. a measured oil temperature), unvalidated.
    extra : dict of str to str
        Further columns of ``runs.csv``.
    path : pathlib.Path or None
        The log file it was read from.

    Notes
    -----
    Compared by identity (``eq=False``): runs hold arrays.
    """

    run: str
    file: str
    purpose: str
    start: str
    t: FloatArray
    u: FloatArray
    theta_u: FloatArray
    theta_l: FloatArray
    u_c: float | None = None
    order: int = 0
    started_at: str | None = None
    channels: dict[str, FloatArray] = field(default_factory=dict)
    extra: dict[str, str] = field(default_factory=dict)
    path: Path | None = None

    def __post_init__(self) -> None:
        if self.purpose not in PURPOSES:
            raise ValueError(
                f"run {self.run!r}: purpose must be one of {PURPOSES}, got {self.purpose!r}"
            )
        if self.start not in STARTS:
            raise ValueError(f"run {self.run!r}: start must be one of {STARTS}, got {self.start!r}")
        if (self.purpose == "steady_state") != (self.u_c is not None):
            raise ValueError(
                f"run {self.run!r}: u_c is required for steady_state runs and must be None for "
                f"identification runs (purpose={self.purpose!r}, u_c={self.u_c!r})"
            )
        if self.u_c is not None:
            object.__setattr__(self, "u_c", float(self.u_c))
        n = None
        for name in LOG_COLUMNS:
            arr = _frozen_array(getattr(self, name), name)
            if n is not None and arr.size != n:
                raise ValueError(
                    f"run {self.run!r}: t, u, theta_u, theta_l must have equal lengths, got "
                    f"{[np.size(getattr(self, c)) for c in LOG_COLUMNS]}"
                )
            n = arr.size
            object.__setattr__(self, name, arr)
        channels = {}
        for name, values in self.channels.items():
            arr = _frozen_array(values, name)
            if arr.size != n:
                raise ValueError(
                    f"run {self.run!r}: channel {name!r} has {arr.size} samples, not {n}"
                )
            channels[str(name)] = arr
        object.__setattr__(self, "channels", channels)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def sample_rate(self) -> float:
        """``1 / median(diff(t))`` [Hz] (robust to jitter and single dropped samples)."""
        if self.t.size < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))


@dataclass(frozen=True, slots=True, eq=False)
class Condition:
    """A validated condition: metadata and runs in recorded order (``runs.csv`` row order)."""

    info: ConditionInfo
    runs: tuple[Run, ...]

    @property
    def id(self) -> str:
        return self.info.id

    @property
    def steady_state_runs(self) -> tuple[Run, ...]:
        """The steady_state runs, in recorded order."""
        return tuple(r for r in self.runs if r.purpose == "steady_state")

    @property
    def identification_runs(self) -> tuple[Run, ...]:
        """The identification runs, in recorded order."""
        return tuple(r for r in self.runs if r.purpose == "identification")

    def get(self, run_id: str) -> Run:
        """The run with id ``run_id``."""
        for r in self.runs:
            if r.run == run_id:
                return r
        raise KeyError(
            f"condition {self.id!r} has no run {run_id!r}; runs: {[r.run for r in self.runs]}"
        )

    def summary(self) -> pd.DataFrame:
        """One row per run in recorded order: run, purpose, u_c [V] (NaN for identification),
        start, duration_s, sample_rate_Hz, n_samples."""
        return pd.DataFrame(
            {
                "run": [r.run for r in self.runs],
                "purpose": [r.purpose for r in self.runs],
                "u_c": np.array([np.nan if r.u_c is None else r.u_c for r in self.runs], float),
                "start": [r.start for r in self.runs],
                "duration_s": np.array([r.duration for r in self.runs], float),
                "sample_rate_Hz": np.array([r.sample_rate for r in self.runs], float),
                "n_samples": np.array([r.n_samples for r in self.runs], dtype=np.int64),
            }
        )
