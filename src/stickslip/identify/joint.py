"""The identification of every condition (:func:`identify`): prepare the runs, screen each
condition, fit those that may share parameters jointly and the others alone, stage 1 then
stage 2, holding what the data do not determine."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping, Sequence

import pandas as pd

from ..logs import Condition
from .equation_error import fit_equation_error, labeller
from .identifiability import Direction, Undetermined, held_value, holdable
from .output_error import fit_output_error
from .prepare import Prepared, prepare_run
from .results import Identification, IdentificationResult, flagged_result
from .screening import consistency, screen_condition
from .settings import FIT_NAMES, STRIBECK_SHAPE, IdentificationSettings

log = logging.getLogger(__name__)


def identify(conditions: Sequence[Condition], settings: IdentificationSettings | None = None,
             threads: int = 1) -> Identification:
    """Identify every condition's model: screen each condition, fit those that may share
    parameters jointly and the others alone (stage 1, then stage 2 unless disabled).

    Parameters the data do not determine are held at ``settings.defaults`` or else at
    :data:`stickslip.identify.identifiability.DEFAULTS`. ``threads``: for stage 2's
    simulations (the result does not depend on it).
    """
    settings = settings or IdentificationSettings()
    defaults = settings.defaults
    names = tuple(c.id for c in conditions)
    prepared = {c.id: [prepare_run(c.id, r, settings) for r in c.runs] for c in conditions}
    log.info("prepared %d runs of %d conditions", sum(map(len, prepared.values())),
             len(conditions))
    screening = {c.id: screen_condition(c, prepared[c.id], settings, defaults)
                 for c in conditions}
    status: dict[str, str] = {}
    notes: dict[str, str] = {}
    for name, sc in screening.items():
        if not sc.usable:
            status[name], notes[name] = "failed", "; ".join(sc.problems)
            log.warning("%s cannot be identified: %s", name, notes[name])
    usable = [screening[n] for n in names if screening[n].usable]
    joint, apart = consistency(usable, settings.shared)
    for name, why in apart.items():
        log.warning("%s is quarantined from the joint estimate: %s", name, why)
    plan = ([(joint, settings)] if joint else []) + [
        ([name], dataclasses.replace(settings, shared=())) for name in apart]
    by_name = {c.id: c for c in conditions}
    groups = []
    while plan:
        members, group_settings = plan.pop(0)
        try:
            result = _identify_group([by_name[n] for n in members], prepared, group_settings,
                                     defaults, threads)
        except _Unidentifiable as err:
            if len(members) > 1:
                # One condition must not spoil the others: identify each member alone.
                log.warning("the joint fit of %s failed (%s); identifying each alone",
                            ", ".join(members), err)
                for n in members:
                    apart[n] = f"the joint fit failed ({err}), so identified alone"
                plan[:0] = [([n], dataclasses.replace(settings, shared=())) for n in members]
                continue
            for n in members:
                status[n], notes[n] = "failed", str(err)
            log.warning("%s cannot be identified: %s", ", ".join(members), err)
            continue
        groups.append(result)
        for n in members:
            status[n] = "joint" if group_settings is settings else "alone"
            if n in apart:
                notes[n] = apart[n]
    return Identification(names, screening, status, notes, tuple(groups), settings)


class _Unidentifiable(ValueError):
    """The data of a group of conditions do not determine some parameter without a value to
    hold."""


def _identify_group(conditions: Sequence[Condition], prepared: Mapping[str, list[Prepared]],
                    settings: IdentificationSettings, defaults: Mapping[str, float] | None,
                    threads: int = 1) -> IdentificationResult:
    """Stages 1 and 2 for conditions fitted together (sharing ``settings.shared``)."""
    names = [c.id for c in conditions]
    cond_index = {n: i for i, n in enumerate(names)}
    known = [{k: float(v) for k, v in c.info.known.items()} for c in conditions]
    runs = [r for n in names for r in prepared[n]]
    ee = fit_equation_error(runs, names, known, settings, defaults=defaults)
    log.info("equation error: %d upper and %d lower windows (%s); held %s",
             ee.n_windows_upper, ee.n_windows_lower, ", ".join(names),
             {names[c]: sorted(h) for c, h in enumerate(ee.held) if h} or "none")
    if any(ee.unresolved):
        raise _Unidentifiable(next(u for u in ee.unresolved if u)[0])
    if not settings.output_error:
        ses = [{n: {"jacobian": float("nan"), "bootstrap": ee.standard_errors[c][n]}
                for n in FIT_NAMES if n not in known[c] and n not in ee.held[c]}
               for c in range(len(names))]
        stats = [{"stage": "equation_error", "rms_upper": ee.rms_upper,
                  "rms_lower": ee.rms_lower} for _ in names]
        corr = [pd.DataFrame() for _ in names]
        result = flagged_result(names, ee.values, ses, corr, stats, settings, known, ee)
    else:
        result = fit_output_error(runs, names, cond_index, known, ee, settings, threads)
        held = [dict(h) for h in ee.held]
        # Directions the shooting equations leave open: hold what can be held and refit until
        # none is left; holding one parameter can leave its partner open in turn (one of the
        # Stribeck shape on flat friction). A round that can hold nothing more fails the group.
        while result.undetermined:
            if not sum(_hold_along(d, held, names, known, defaults)
                       for d in result.undetermined):
                raise _Unidentifiable("the data do not determine the combination "
                                      f"{result.undetermined[0].text(labeller(names))}")
            ee = dataclasses.replace(ee, held=held)
            result = fit_output_error(runs, names, cond_index, known, ee, settings, threads)
    for c, name in enumerate(names):
        try:
            result.parameters(c)
        except ValueError as err:  # never hand a degenerate model downstream
            raise _Unidentifiable(f"the identified model of {name} is not physical: {err}"
                                  ) from None
    return result


def _hold_along(d: Direction, held: list[dict[str, Undetermined]], names: Sequence[str],
                known: Sequence[Mapping[str, float]], defaults: Mapping[str, float] | None
                ) -> int:
    """Hold (in ``held``, per condition) the holdable parameter with the largest component of
    the undetermined direction ``d``; the whole Stribeck shape of a condition if it is one of
    the shape's pair, as stage 1 does. Returns how many parameters it newly held."""
    label_text = labeller(list(names))
    options = [lab for lab in d.components if holdable(lab[0], defaults)]
    if not options:
        raise _Unidentifiable(f"the data do not determine the combination "
                              f"{d.text(label_text)}, and none of its parameters has a value "
                              "to hold")
    name, which = max(options, key=lambda lab: abs(d.components[lab]))
    group = STRIBECK_SHAPE if name in STRIBECK_SHAPE else (name,)
    why = (f"the output-error fit determines only the combination {d.text(label_text)} "
           f"(singular value {d.ratio:.1e} of the largest)")
    count = 0
    for c in (range(len(names)) if which == "shared" else [int(which)]):
        for n in group:
            if n in known[c] or n in held[c] or not holdable(n, defaults):
                continue
            count += 1
            log.info("holding %s of %s: %s", n, names[c], why)
            value, held_at = held_value(n, defaults)
            held[c][n] = Undetermined(value, held_at, why if n == name else
                                      f"{why}; held with {name}: the Stribeck shape is held "
                                      "whole")
    return count
