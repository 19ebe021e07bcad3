"""The virtual set-up: a digital copy of the drill-string rig that writes measured logs.

It is the model of :mod:`stickslip.simulate` plus what a real laboratory adds:

**Sensing** (:class:`Sensing`)
    Incremental encoders on both discs (``counts_per_rev``; the reading is
    ``q floor(theta/q + phase)``, ``q = 2 pi / counts``, with a random sub-count phase per run,
    so angles are quantised, continuous and start near 0); a fixed sample rate; a DAC that
    quantises the commanded voltage (``dac_bits`` over the amplifier's range) and an amplifier
    that clips it to ``u_range`` and adds white noise of standard deviation ``u_noise_V``, held
    over each sample interval. The log's ``u`` column is the *commanded* (quantised, clipped)
    voltage; the noise acts on the rig but is not in the log, as in a lab that logs its set-point.
    By default every run starts at the same physical angle, which the log's angles give (an
    index-aligned encoder); with ``zero_per_run`` the discs keep the angle where the last run
    left them and each run's log starts at 0 (incremental encoders reset at the run's start),
    so the physical phase of an angle-dependent friction differs between runs and is unknown,
    unless the log has the lower encoder's index channel (``index_channel``).

**Protocols** (:class:`Protocol`)
    Identification runs: a voltage staircase up and down from rest, the same at negative
    voltages, and a few constant-voltage runs from rest. Steady-state runs: a ``u_c`` grid,
    each from rest and spun up (a few seconds at ``spin_up_u``, then the step to ``u_c``), long
    enough to settle. Runs are recorded one
    after another with a pause in between; friction states with memory across runs (the oil's
    temperature) carry over, cooling during the pause.

**Physical effects the paper's model lacks** (:data:`EFFECTS`, one ``strength`` each)
    ``position_friction``  normal-force ripple / brake-disc run-out: the lower-disc friction is
                           multiplied by ``1 + strength cos(theta_l + phase)`` [-]
    ``frictional_memory``  friction lag: the Stribeck part sees the velocity filtered with time
                           constant ``strength`` [s] (``tau dv_f/dt = omega_l - v_f``); with
                           ``form: slip`` a LuGre-type state instead, its Stribeck factor
                           relaxing over a slip angle ``strength`` [rad] (``memory_slip``)
    ``dwell_stiction``     static friction grows while sticking towards ``T_sl (1 + strength)``
                           with time constant 2 s and decays within 0.02 s of slipping [-]
    ``thermal_drift``      the oil warms with the lower-disc friction power
                           (``C dTheta/dt = T_fl omega_l - h dTheta``, C = 30 J/K, h = 0.05 W/K,
                           10 min time constant); viscous friction falls as ``exp(-strength
                           dTheta)`` and the Stribeck velocity rises as ``exp(+strength dTheta)``
                           [1/K], over a run and across runs
    ``string_damping``     a viscous torque ``strength (omega_l - omega_u)`` in the string, on
                           both discs [N m s/rad]
    ``motor_lag``          the motor torque follows the voltage with a first-order lag of time
                           constant ``strength`` [s] (armature inductance, amplifier bandwidth):
                           an effect outside the candidates of :mod:`stickslip.discrepancy`
    ``quadratic_drag``     a drag torque ``strength omega_l |omega_l|`` on the lower disc
                           [N m s^2/rad^2]: not a missing cause but a friction curve outside
                           eq. (4)'s form, which the diagnosis must refine, not name
    The equations are those of :class:`stickslip.model.ExtendedStribeck`; each effect is declared
    once, with its parameters and its form here, in :mod:`stickslip.effects`.

Everything is deterministic given the seed: each condition draws from its own generator,
seeded by the global seed and the condition's id. The ground truth (parameters, effect and
strength) is written apart from the logs (``truth/<condition>.json``); the pipeline never reads
it.

Command line: ``python -m stickslip.rig SPEC.yaml --out data/raw --truth data/truth``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from scipy.signal import lfilter

from .effects import REGISTRY
from .logs import INDEX_CHANNEL, ConditionInfo, Run, write_condition
from .model import NOMINAL, ExtendedStribeck, Parameters, parameter_set
from .signals import quantise
from .simulate import State, VoltageSchedule, simulate

FloatArray = npt.NDArray[np.float64]

#: Effect name -> (what ``strength`` means, unit): ``none`` and the effects of
#: :data:`stickslip.effects.REGISTRY` (their rig form, :meth:`stickslip.effects.Effect.rig_form`).
EFFECTS: dict[str, tuple[str, str]] = {
    "none": ("no hidden effect", "-"),
    **{name: effect.strength for name, effect in REGISTRY.items()},
}


@dataclass(frozen=True, slots=True)
class Sensing:
    """Encoders, sampling, DAC and amplifier (see module docstring)."""

    counts_per_rev_upper: int = 2000
    counts_per_rev_lower: int = 2000
    sample_rate_Hz: float = 200.0
    u_range: tuple[float, float] = (-10.0, 10.0)
    dac_bits: int = 12
    u_noise_V: float = 0.005
    # Whether the logger writes the clock time of each run (runs.csv, started_at): many labs'
    # exports have none.
    log_started_at: bool = True
    # Whether each run's logged angles start at 0 while the discs keep their physical angle
    # from the last run (incremental encoders reset per run; module docstring).
    zero_per_run: bool = False
    # Whether the log has the lower encoder's index channel (stickslip.logs.INDEX_CHANNEL: 1 at
    # the samples where the disc has passed its index mark, at physical angle 0, since the
    # sample before).
    index_channel: bool = False

    @property
    def u_quantum(self) -> float:
        return (self.u_range[1] - self.u_range[0]) / 2**self.dac_bits


@dataclass(frozen=True, slots=True)
class Protocol:
    """The runs recorded per condition, in this order: identification, then steady state.

    Voltages [V], durations [s]. Steady-state runs go through the ``u_c`` grid once per start
    in ``steady_starts`` (default: from rest and spun up, interleaved rest, spun_up, rest, ...)
    in increasing ``u_c``.
    """

    staircase_levels: tuple[float, ...] = (0.4, 0.8, 1.2, 1.6, 2.0, 2.5, 3.0, 3.5, 4.0)
    staircase_dwell_s: float = 12.0
    # The same staircase at negative voltages: it separates the upper disc's asymmetry
    # (dT_su, db_u), which runs in one direction cannot.
    negative_staircase: bool = True
    constant_u: tuple[float, ...] = (0.6, 1.5, 3.0)
    constant_duration_s: float = 40.0
    steady_u_c: tuple[float, ...] = (0.3, 0.6, 0.9, 1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0, 3.4,
                                     3.8, 4.3, 5.0)
    steady_duration_s: float = 60.0
    spin_up_u: float = 6.0
    spin_up_s: float = 8.0
    pause_s: float = 120.0
    steady_starts: tuple[str, ...] = ("rest", "spun_up")

    def __post_init__(self) -> None:
        unknown = set(self.steady_starts) - {"rest", "spun_up"}
        if unknown or not self.steady_starts:
            raise ValueError(f"protocol: steady_starts must be a non-empty subset of "
                             f"('rest', 'spun_up'), got {self.steady_starts!r}")
        low = [u for u in self.steady_u_c if abs(u) >= abs(self.spin_up_u)]
        if "spun_up" in self.steady_starts and low:
            raise ValueError(f"protocol: spin_up_u = {self.spin_up_u} V does not spin up to "
                             f"u_c = {low} V (a spin-up is a higher voltage before the step)")


@dataclass(frozen=True, slots=True)
class Effect:
    """One hidden physical effect and its strength (units in :data:`EFFECTS`)."""

    name: str = "none"
    strength: float = 0.0
    phase: float = 0.0  # position_friction only [rad]
    #: Further fields of the effect's law, beyond what ``strength`` sets (e.g.
    #: ``(("ripple_order", 2.0),)``: a ripple twice per revolution).
    law: tuple[tuple[str, float], ...] = ()
    #: The form of the effect's law where it has several (``Effect.forms``: a friction
    #: memory's ``lag`` or LuGre-type ``slip``, of which ``strength`` is the time or the
    #: angle); empty: its first.
    form: str = ""

    def __post_init__(self) -> None:
        if self.name not in EFFECTS:
            raise ValueError(f"unknown effect {self.name!r}; known: {sorted(EFFECTS)}")
        forms = REGISTRY[self.name].forms if self.name in REGISTRY else ("",)
        if self.form and self.form not in forms:
            raise ValueError(f"effect {self.name!r} has no form {self.form!r}; its forms: "
                             f"{[f for f in forms if f]}")
        if self.strength < 0.0:
            raise ValueError(f"effect strength must be >= 0, got {self.strength}")
        own = REGISTRY[self.name].law_fields if self.name in REGISTRY else ()
        unknown = sorted(set(dict(self.law)) - set(own))
        if unknown:
            raise ValueError(f"effect {self.name!r} has no law fields {unknown}; its fields: "
                             f"{list(own)}")

    @property
    def strength_meaning(self) -> tuple[str, str]:
        """What ``strength`` means in this effect's form, and its unit."""
        if self.name in REGISTRY:
            return REGISTRY[self.name].strength_of(**({"form": self.form} if self.form else {}))
        return EFFECTS[self.name]

    def apply(self, params: Parameters) -> tuple[Parameters, ExtendedStribeck]:
        """The true parameter set and lower-disc law with this effect built in."""
        base = params.lower_friction
        kw: dict[str, float] = {}
        if self.name in REGISTRY:
            kw, fields = REGISTRY[self.name].rig_form(
                self.strength, self.phase, base.T_sl, **({"form": self.form} if self.form
                                                         else {}))
            kw = {**kw, **dict(self.law)}
            if fields:
                params = params.replace(**fields)
        return params, ExtendedStribeck.from_law(base, **kw)


@dataclass(frozen=True, slots=True)
class ConditionSpec:
    """One condition of the virtual set-up: its metadata and its true model."""

    info: ConditionInfo
    params: Parameters
    effect: Effect = field(default_factory=Effect)


@dataclass(frozen=True, slots=True)
class RecordedRun:
    """A run as the rig recorded it: the log's run plus what the lab could not see."""

    run: Run
    true_u: FloatArray  # applied voltage, noise included [V]
    final_friction_state: tuple[float, ...]


def _seed_for(seed: int, condition_id: str) -> np.random.Generator:
    return np.random.default_rng([int(seed), zlib.crc32(condition_id.encode())])


def _schedule_plan(protocol: Protocol) -> list[dict[str, Any]]:
    """The runs of one condition as (name, purpose, start, voltage steps, duration)."""
    plan: list[dict[str, Any]] = []
    levels = list(protocol.staircase_levels)
    stairs = levels + levels[-2::-1]
    dwell = protocol.staircase_dwell_s
    plan.append({"run": "id_staircase", "purpose": "identification", "start": "rest",
                 "times": [i * dwell for i in range(len(stairs))], "values": stairs,
                 "duration": dwell * len(stairs), "u_c": None})
    if protocol.negative_staircase:
        plan.append({**plan[0], "run": "id_staircase_neg", "values": [-u for u in stairs]})
    for k, u in enumerate(protocol.constant_u, start=1):
        plan.append({"run": f"id_const_{k:02d}", "purpose": "identification", "start": "rest",
                     "times": [0.0], "values": [u], "duration": protocol.constant_duration_s,
                     "u_c": None})
    spin = abs(protocol.spin_up_u)
    for k, u_c in enumerate(protocol.steady_u_c, start=1):
        if "rest" in protocol.steady_starts:
            plan.append({"run": f"ss_{k:02d}_rest", "purpose": "steady_state", "start": "rest",
                         "times": [0.0], "values": [u_c],
                         "duration": protocol.steady_duration_s, "u_c": u_c})
        if "spun_up" in protocol.steady_starts:
            # A negative u_c is spun up in its own direction.
            plan.append({"run": f"ss_{k:02d}_spun", "purpose": "steady_state",
                         "start": "spun_up", "times": [0.0, protocol.spin_up_s],
                         "values": [math.copysign(spin, u_c) if u_c else spin, u_c],
                         "duration": protocol.spin_up_s + protocol.steady_duration_s,
                         "u_c": u_c})
    return plan


def record_condition(spec: ConditionSpec, sensing: Sensing, protocol: Protocol, seed: int,
                     start_time: datetime = datetime(2026, 1, 5, 9, 0, 0)
                     ) -> list[RecordedRun]:
    """Run the protocol on the virtual set-up of one condition; returns the runs in order."""
    rng = _seed_for(seed, spec.info.id)
    params, lower = spec.effect.apply(spec.params)
    dt = 1.0 / sensing.sample_rate_Hz
    lo, hi = sensing.u_range
    q_u = sensing.u_quantum
    z_l = (0.0,) * lower.n_states
    theta_start = 0.0  # the lower disc's physical angle at a run's start [rad]
    clock = start_time
    out: list[RecordedRun] = []
    for item in _schedule_plan(protocol):
        n = int(round(item["duration"] / dt)) + 1
        t = np.arange(n) * dt
        commanded = VoltageSchedule.steps(item["times"], item["values"])(t)
        commanded = np.clip(quantise(commanded, q_u), lo, hi)  # DAC, amplifier limits
        applied = commanded + sensing.u_noise_V * rng.standard_normal(n)
        if spec.effect.name in REGISTRY and REGISTRY[spec.effect.name].motor:
            applied = _first_order_lag(applied, dt, REGISTRY[spec.effect.name].motor_lag(
                spec.effect.strength))
        schedule = VoltageSchedule.steps(t, applied)
        res = simulate(params, schedule, t, lower=lower,
                       initial=State(theta_u=theta_start, z_l=z_l))
        if not res.success:
            raise RuntimeError(f"{spec.info.id}/{item['run']}: simulation failed: {res.message}")
        phases = rng.uniform(0.0, 1.0, 2)
        # The encoders read from 0 at the start of the run (the physical angle is theta_start).
        theta_u, theta_l = res.theta_u - theta_start, res.theta_l - theta_start
        if sensing.zero_per_run:  # the next run starts where this one ended
            theta_start = float(np.mod(res.theta_l[-1], 2.0 * np.pi))
        run = Run(
            run=item["run"], file=f"{item['run']}.csv.gz", purpose=item["purpose"],
            start=item["start"], t=t, u=commanded,
            theta_u=quantise(theta_u, 2.0 * np.pi / sensing.counts_per_rev_upper, phases[0]),
            theta_l=quantise(theta_l, 2.0 * np.pi / sensing.counts_per_rev_lower, phases[1]),
            u_c=item["u_c"],
            started_at=clock.isoformat(timespec="seconds") if sensing.log_started_at else None,
            channels={INDEX_CHANNEL: _index_pulses(res.theta_l)} if sensing.index_channel
            else {},
        )
        z_l = lower.after_pause(res.final_state.z_l, protocol.pause_s)
        out.append(RecordedRun(run, applied, tuple(res.final_state.z_l)))
        clock += timedelta(seconds=item["duration"] + protocol.pause_s)
    return out


def _index_pulses(theta_l: FloatArray) -> FloatArray:
    """An index channel: 1 at the samples where the physical angle ``theta_l`` has crossed a
    multiple of 2 pi (the mark) since the sample before, else 0."""
    turn = np.floor(np.asarray(theta_l, float) / (2.0 * np.pi))
    return np.concatenate([[0.0], (np.diff(turn) != 0).astype(float)])


def _first_order_lag(u: FloatArray, dt: float, tau: float) -> FloatArray:
    """``tau dy/dt = u - y`` for ``u`` held over each sample interval, from ``y = 0`` (the motor
    was off during the pause); exact at the samples."""
    if tau <= 0.0:
        return u
    e = math.exp(-dt / tau)
    return lfilter([0.0, 1.0 - e], [1.0, -e], u)


# ---------------------------------------------------------------------------------------------
# Specification file and command line
# ---------------------------------------------------------------------------------------------
def _dataclass_from(cls, mapping: Mapping[str, Any] | None, where: str):
    mapping = dict(mapping or {})
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(mapping) - names
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; expected {sorted(names)}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in mapping.items()})


def read_spec(path: str | Path) -> tuple[int, Sensing, Protocol, list[ConditionSpec]]:
    """Read a virtual set-up specification (YAML; see ``data/virtual_setup.yaml``)."""
    path = Path(path)
    spec = yaml.safe_load(path.read_text())
    sensing = _dataclass_from(Sensing, spec.get("sensing"), f"{path}: sensing")
    protocol = _dataclass_from(Protocol, spec.get("protocol"), f"{path}: protocol")
    base = parameter_set(spec.get("mechanics", "nominal"))
    conditions = []
    for entry in spec["conditions"]:
        where = f"{path}: condition {entry.get('id')!r}"
        friction = entry.get("lower_friction", {})
        unknown = set(friction) - {"T_sl", "T_cl", "omega_sl", "delta_sl", "b_l"}
        if unknown:
            raise ValueError(f"{where}: unknown lower_friction key(s) {sorted(unknown)}")
        params = base.replace(**friction, name=str(entry["id"]))
        info = ConditionInfo(
            id=str(entry["id"]), normal_force_N=float(entry["normal_force_N"]),
            temperature_C=tuple(float(x) for x in entry["temperature_C"]),
            lubricant=str(entry.get("lubricant", "ondina oil 68")),
            known={k: float(getattr(params, k)) for k in entry.get("known", ["k_m"])},
            notes=str(entry.get("notes", "")),
        )
        effect = _dataclass_from(Effect, entry.get("effect"), f"{where}: effect")
        conditions.append(ConditionSpec(info, params, effect))
    return int(spec.get("seed", 0)), sensing, protocol, conditions


def truth_record(spec: ConditionSpec, seed: int, sensing: Sensing, protocol: Protocol,
                 runs: Sequence[RecordedRun]) -> dict[str, Any]:
    """The ground truth of one condition (never read by the pipeline)."""
    params, lower = spec.effect.apply(spec.params)
    return {
        "condition": spec.info.id,
        "seed": seed,
        "parameters": params.to_documented_dict()["parameters"],
        "lower_friction_law": {"class": type(lower).__name__,
                               **{f.name: getattr(lower, f.name)
                                  for f in dataclasses.fields(lower)}},
        "effect": {"name": spec.effect.name, "strength": spec.effect.strength,
                   "unit": spec.effect.strength_meaning[1],
                   "meaning": spec.effect.strength_meaning[0], "phase": spec.effect.phase,
                   **({"form": spec.effect.form} if spec.effect.form else {})},
        "sensing": dataclasses.asdict(sensing),
        "protocol": dataclasses.asdict(protocol),
        "final_friction_state": {r.run.run: list(r.final_friction_state) for r in runs},
    }


def generate(spec_path: str | Path, out_dir: str | Path, truth_dir: str | Path,
             only: Sequence[str] | None = None) -> list[Path]:
    """Write every condition of a specification: logs to ``out_dir``, truth to ``truth_dir``."""
    seed, sensing, protocol, conditions = read_spec(spec_path)
    written = []
    for spec in conditions:
        if only and spec.info.id not in only:
            continue
        runs = record_condition(spec, sensing, protocol, seed)
        folder = Path(out_dir) / spec.info.id
        if folder.exists():  # stale logs would be reported as unlisted files
            for old in folder.rglob("*.csv*"):
                old.unlink()
        write_condition(folder, spec.info, [r.run for r in runs], float_format="%.6f")
        truth = Path(truth_dir) / f"{spec.info.id}.json"
        truth.parent.mkdir(parents=True, exist_ok=True)
        truth.write_text(json.dumps(truth_record(spec, seed, sensing, protocol, runs),
                                    indent=2) + "\n")
        written.append(folder)
    return written


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m stickslip.rig",
                                     description="Record logs on the virtual drill-string set-up.")
    parser.add_argument("spec", help="specification YAML (e.g. data/virtual_setup.yaml)")
    parser.add_argument("--out", default="data/raw", help="where condition folders go")
    parser.add_argument("--truth", default="data/truth", help="where the ground truth goes")
    parser.add_argument("--only", nargs="*", help="condition ids to (re)generate")
    args = parser.parse_args(argv)
    for folder in generate(args.spec, args.out, args.truth, args.only):
        print(f"wrote {folder}")


if __name__ == "__main__":
    main()


__all__ = ["EFFECTS", "NOMINAL", "ConditionSpec", "Effect", "Protocol", "RecordedRun",
           "Sensing", "generate", "read_spec", "record_condition", "truth_record"]
