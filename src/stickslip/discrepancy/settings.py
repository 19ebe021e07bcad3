"""The options of the diagnosis (config block ``discrepancy``)."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..identify import IdentificationSettings

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DiscrepancySettings:
    """Options of the diagnosis (config block ``discrepancy``).

    ``window_s`` [s], ``stick_min_s`` [s], ``velocity_window_s`` [s]: as in
    :class:`stickslip.identify.IdentificationSettings`; ``stride``: window spacing as a fraction
    of ``window_s``; ``folds``: cross-validation folds over runs; ``alpha``: significance level
    of each test; ``min_gain``: smallest relative held-out gain that counts; ``curve``: test
    the flexible friction curve first (shape before physics); ``max_causes``;
    ``generic``: run the test for unexplained structure; ``simulate``: the before/after
    simulations of the steady-state runs and the extended diagram; ``sweep_step`` [V]: voltage
    step of the extended diagram; ``unit_s`` [s]: length of the stretches of a run that are the
    units of the held-out tests (a few stick-slip cycles).
    """

    window_s: float = 0.4
    stick_min_s: float = 0.1
    velocity_window_s: float = 0.2
    stride: float = 0.5
    folds: int = 6
    alpha: float = 0.001
    min_gain: float = 0.01
    curve: bool = True
    max_causes: int = 2
    generic: bool = True
    simulate: bool = True
    sweep_step: float = 0.1
    unit_s: float = 10.0

    def __post_init__(self) -> None:
        if self.folds < 2:
            raise ValueError(f"discrepancy.folds must be >= 2, got {self.folds}")
        if not 0.0 < self.alpha < 0.5:
            raise ValueError(f"discrepancy.alpha must be in (0, 0.5), got {self.alpha}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, object] | None) -> DiscrepancySettings:
        return cls(**dict(mapping or {}))

    def identification(self) -> IdentificationSettings:
        return IdentificationSettings(window_s=self.window_s, stick_min_s=self.stick_min_s,
                                      velocity_window_s=self.velocity_window_s)
