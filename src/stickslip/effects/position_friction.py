"""Position-dependent friction (normal-force ripple, brake-disc run-out): the lower disc's
Coulomb-Stribeck torque times ``1 + ripple cos(ripple_order theta_l + ripple_phase)``; the
candidate fits as many harmonics of the angle as the held-out gain supports, with one phase
for every run or, where each run's angle has a zero of its own (incremental encoders reset at
each run), a phase per run."""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .base import (
    PER_RUN_SEPARATOR,
    Constraint,
    Effect,
    EffectParameter,
    FloatArray,
    per_run_name,
    run_of_name,
)

#: Largest ``|a|`` and ``|b|`` of the fitted ripple ``1 + a cos + b sin``: an amplitude below
#: 0.99, so that the friction stays positive (``ExtendedStribeck`` needs ``ripple < 1``); with
#: ``H`` harmonics each coefficient is bounded by this over ``H``.
RIPPLE_BOUND = 0.7
#: A run gets coefficients of its own (the per-run form) only if its lower disc turns through
#: at least this many revolutions: over less, ``cos`` and ``sin`` of the angle are smooth in
#: time and would fit a slow drift of the run's friction (oil heating) as a ripple.
MIN_TRAVEL_REV = 2.0


def _names(h: int) -> tuple[str, str]:
    """The coefficients of harmonic ``h`` (the first keeps its plain names)."""
    suffix = "" if h == 1 else f"_{h}"
    return f"ripple_cos{suffix}", f"ripple_sin{suffix}"


class PositionFriction(Effect):
    """The virtual set-up multiplies the lower-disc friction by ``1 + strength
    cos(ripple_order theta_l + phase)``; the candidate fits ``1 + sum_h a_h cos(h theta_l) +
    b_h sin(h theta_l)``, ``h = 1..H`` (``H`` in :attr:`orders`, chosen by the held-out gain),
    on the nominal fit's Coulomb-Stribeck level (in slip, and at break-away on ``T_sl``). The
    simulator takes one harmonic: the extended model's law has the largest.

    **A phase per run.** Incremental encoders restart at 0 in every run, so the same logged
    angle is another place on the brake disc in each run, and one phase for all runs fits
    nothing. The per-run form gives each run its own ``a_h, b_h`` (that run's phase and
    amplitude) in the runs that turn :data:`MIN_TRAVEL_REV` revolutions; a held-out run's
    coefficients are fitted on half of its stretches and predict the other half
    (:meth:`stickslip.discrepancy.Fitter.cross_validate`).
    ``condition.yaml``'s ``angle_zero`` says which form applies (``per_run``, ``shared``), or
    the lower encoder's index channel, to which the angles are then referred (``shared``);
    neither, both are tried (:meth:`per_run_forms`)."""

    name = "position_friction"
    strength = ("relative amplitude of the friction ripple over one revolution", "-")
    parameters = (
        EffectParameter("ripple", "-", 0.0, "relative amplitude of the friction ripple"),
        EffectParameter("ripple_phase", "rad", 0.0, "phase of the ripple in the lower-disc "
                        "angle"),
        EffectParameter("ripple_order", "1/rev", 1.0, "periods of the ripple per revolution"),
    )
    law_fields = ("ripple", "ripple_phase", "ripple_order")
    description = ("friction that varies with the lower disc's angle (normal-force ripple, "
                   "brake-disc run-out)")
    acts_in = ("lower", "breakaway")
    extension_units = {"ripple": "-", "ripple_phase": "rad", "ripple_order": "1/rev",
                       "harmonics": "-", "phase_per_run": "-", "runs_with_phase": "-"}
    orders = (1, 2, 3)

    def per_run_forms(self, obs: Any) -> tuple[bool, ...]:
        return {"per_run": (True,), "shared": (False,)}.get(obs.angle_zero, (False, True))

    def rig_form(self, strength: float, phase: float, T_sl: float
                 ) -> tuple[dict[str, float], dict[str, float]]:
        return {"ripple": strength, "ripple_phase": phase}, {}

    def add_columns(self, cols: dict[str, dict[str, FloatArray]], obs: Any,
                    nl: Mapping[str, float], ref: Any, order: int = 1, per_run: bool = False
                    ) -> None:
        if ref is None:
            return
        lo, th = obs.lower, obs.theta_l

        def ripple(h: int, f: Any) -> tuple[FloatArray, FloatArray]:
            return (lo.direction * lo.integral(ref.level * f(h * th)),
                    ref.T_sl * f(h * th[obs.breakaway_sample]))

        for h in range(1, order + 1):
            for name, f in zip(_names(h), (np.cos, np.sin), strict=True):
                # On the fixed reference level, no nonlinear parameter: once for every design.
                shared = ref.once(name, functools.partial(ripple, h, f))
                own = ({name: shared} if not per_run else ref.once(
                    f"{name} per run", functools.partial(_per_run, obs, ref, name, shared)))
                for n, (c_lower, c_break) in own.items():
                    cols["lower"][n], cols["breakaway"][n] = c_lower, c_break

    def constraints(self, obs: Any, nl: Mapping[str, float], ref: Any, order: int = 1,
                    per_run: bool = False) -> list[Constraint]:
        runs = _turning_runs(obs, ref) if per_run else [None]
        return [({n if k is None else per_run_name(n, k): sign}, -RIPPLE_BOUND / order)
                for h in range(1, order + 1) for n in _names(h) for k in runs
                for sign in (1.0, -1.0)]

    def extension(self, fit: Any) -> dict[str, float]:
        """The largest harmonic: ``ripple`` (standard error), ``ripple_phase`` and
        ``ripple_order``; ``harmonics``: how many were fitted (``fit.names``). In the per-run
        form (``phase_per_run`` 1) the ripple is the root of the mean over ``runs_with_phase``
        runs of each run's squared amplitude less its coefficients' variance (unbiased), its
        standard error from their spread, and no phase: the runs' phases refer to zeros of
        their own, none of them the disc's (each simulated run takes its own,
        :meth:`law_fields_of_runs`)."""
        fitted = {n.partition(PER_RUN_SEPARATOR)[0] for n in fit.names}
        harmonics = max(1, sum(_names(h)[0] in fitted for h in self.orders))
        runs = sorted({k for n in fit.names if (k := run_of_name(n)) is not None})
        best: dict[str, float] = {}
        for h in range(1, harmonics + 1):
            ca, cb = _names(h)
            if runs:
                names = [(per_run_name(ca, k), per_run_name(cb, k)) for k in runs]
                power = np.array([fit.value(a) ** 2 + fit.value(b) ** 2 for a, b in names])
                noise = np.array([fit.standard_error(a) ** 2 + fit.standard_error(b) ** 2
                                  for a, b in names])
                fitted_here = power > 0  # (a run outside this fit keeps exact zeros)
                if not fitted_here.any():
                    continue
                # A run's squared amplitude carries its coefficients' noise in quadrature:
                # taken off, so that a weak ripple on short runs does not read high.
                if np.all(np.isfinite(noise[fitted_here])):
                    power = power - noise
                amps = np.sqrt(np.maximum(power[fitted_here], 0.0))
                amp = math.sqrt(max(float(np.mean(power[fitted_here])), 0.0))
                phase = 0.0  # (not reported: see above)
                se = float(np.std(amps, ddof=1) / math.sqrt(amps.size)) if amps.size > 1 \
                    else float("nan")
            else:
                a, b = fit.value(ca), fit.value(cb)
                amp, phase = math.hypot(a, b), math.atan2(-b, a)
                se = math.hypot(fit.standard_error(ca), fit.standard_error(cb)) / math.sqrt(2)
            if not best or amp > best["ripple"]:
                best = {"ripple": amp, "ripple_se": se,
                        **({} if runs else {"ripple_phase": phase}), "ripple_order": float(h)}
        if not best:
            best = {"ripple": 0.0, "ripple_se": float("nan"), "ripple_order": 1.0}
        return {**best, "harmonics": float(harmonics), "phase_per_run": float(bool(runs)),
                "runs_with_phase": float(len(runs))}

    def angle_offsets(self, fit: Any) -> dict[int, float]:
        """Per run of the per-run form (run index -> [rad]): the angle by which the run's
        logged angle is shifted so that its ripple of the largest harmonic ``h`` reads ``cos(h
        (theta_l + offset))``, every run's ripple lined up (empty in the shared form)."""
        h = int(self.extension(fit)["ripple_order"])
        ca, cb = _names(h)
        runs = sorted({k for n in fit.names if (k := run_of_name(n)) is not None})
        return {k: math.atan2(-fit.value(per_run_name(cb, k)), fit.value(per_run_name(ca, k)))
                / h for k in runs}

    def law_fields_of(self, extension: Mapping[str, float]) -> dict[str, float]:
        return {"ripple": extension["ripple"], "ripple_phase": extension.get("ripple_phase", 0.0),
                "ripple_order": extension.get("ripple_order", 1.0)}

    def law_fields_of_runs(self, fit: Any) -> dict[int, dict[str, float]]:
        """In the per-run form each run's own phase of the largest harmonic (the simulated
        law takes the runs' mean amplitude)."""
        h = int(self.extension(fit)["ripple_order"])
        return {k: {"ripple_phase": h * offset} for k, offset in self.angle_offsets(fit).items()}


def _turning_runs(obs: Any, ref: Any = None) -> list[int]:
    """The runs whose lower disc turns at least :data:`MIN_TRAVEL_REV` revolutions (kept on
    ``ref`` when given: every design and constraint of a fit asks)."""
    if ref is not None:
        return ref.once("turning runs", lambda: _turning_runs(obs))
    out = []
    for k in range(obs.n_runs):
        th = obs.theta_l[obs.run_of_sample == k]
        if th.size and float(th.max() - th.min()) >= MIN_TRAVEL_REV * 2.0 * math.pi:
            out.append(k)
    return out


def _per_run(obs: Any, ref: Any, name: str, shared: tuple[FloatArray, FloatArray]
             ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """The per-run form's columns of one coefficient: ``shared``'s columns on each turning
    run's rows alone. (Not made orthogonal to the run's friction level: over the angles where
    stick-slip slips a ripple's mean is not 0, and removing it lost a third of a weak ripple's
    held-out gain and left a level per run for thermal drift to mimic.)"""
    lo, bk = obs.lower, obs.breakaway
    return {per_run_name(name, k): (np.where(lo.run == k, shared[0], 0.0),
                                    np.where(bk.run == k, shared[1], 0.0))
            for k in _turning_runs(obs, ref)}
