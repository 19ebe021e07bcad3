"""The virtual set-up: determinism, round trip through the loader, effects, shipped data."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from stickslip.logs import ConditionInfo, load_condition
from stickslip.model import NOMINAL, ExtendedStribeck
from stickslip.rig import (
    EFFECTS,
    ConditionSpec,
    Effect,
    Protocol,
    Sensing,
    generate,
    record_condition,
)

ROOT = Path(__file__).resolve().parents[1]
SMALL = Protocol(staircase_levels=(0.5, 1.5), staircase_dwell_s=6.0, constant_u=(1.0,),
                 constant_duration_s=10.0, steady_u_c=(1.0, 4.5), steady_duration_s=15.0,
                 spin_up_u=6.0, spin_up_s=4.0, pause_s=60.0)
INFO = ConditionInfo(id="small", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                     lubricant="ondina oil 68", known={"k_m": NOMINAL.k_m})


NO_EFFECT = Effect()
SENSING = Sensing()


def _record(effect=NO_EFFECT, seed=7, sensing=SENSING):
    return record_condition(ConditionSpec(INFO, NOMINAL, effect), sensing, SMALL, seed)


def test_runs_follow_the_protocol_and_the_encoders_quantise():
    runs = [r.run for r in _record()]
    assert [r.run for r in runs[:3]] == ["id_staircase", "id_staircase_neg", "id_const_01"]
    assert [r.purpose for r in runs] == ["identification"] * 3 + ["steady_state"] * 4
    assert [r.start for r in runs[3:]] == ["rest", "spun_up"] * 2
    assert runs[1].u.min() == pytest.approx(-1.5, abs=Sensing().u_quantum)
    q = 2 * np.pi / Sensing().counts_per_rev_lower
    steps = np.diff(runs[0].theta_l) / q
    assert np.allclose(steps, np.round(steps), atol=1e-9)
    spun = runs[4]
    assert spun.u.max() == pytest.approx(6.0, abs=Sensing().u_quantum)
    assert spun.u[-1] == pytest.approx(1.0, abs=Sensing().u_quantum)
    # The clock runs on: each run starts after the previous one and its pause.
    assert runs[1].started_at > runs[0].started_at


def test_protocol_variants_of_other_labs():
    """One start only, negative set-points spun up in their own direction, no clock column."""
    import dataclasses

    protocol = dataclasses.replace(SMALL, negative_staircase=False, steady_starts=("spun_up",),
                                   steady_u_c=(-1.0, 2.0))
    runs = [r.run for r in record_condition(ConditionSpec(INFO, NOMINAL, NO_EFFECT),
                                            Sensing(log_started_at=False), protocol, 7)]
    assert [r.run for r in runs] == ["id_staircase", "id_const_01", "ss_01_spun", "ss_02_spun"]
    assert all(r.started_at is None for r in runs)
    assert runs[2].u.min() == pytest.approx(-6.0, abs=Sensing().u_quantum)
    with pytest.raises(ValueError, match="steady_starts"):
        Protocol(steady_starts=("sometimes",))


def test_encoders_reset_per_run_while_the_discs_keep_their_angle():
    """With ``zero_per_run`` every run's angles are logged from 0, but a later run starts at
    the physical angle the previous one ended at: under a friction ripple its motion differs
    from the same run started at the common angle; the first run does not."""
    ripple = Effect("position_friction", 0.3)
    common, reset = _record(ripple), _record(ripple, sensing=Sensing(zero_per_run=True))
    q = 2 * np.pi / Sensing().counts_per_rev_lower
    assert all(abs(r.run.theta_l[0]) <= q for r in reset)
    assert np.array_equal(common[0].run.theta_l, reset[0].run.theta_l)
    assert not np.array_equal(common[1].run.theta_l, reset[1].run.theta_l)


def test_deterministic_given_the_seed_and_different_across_seeds():
    a, b, c = _record(seed=3), _record(seed=3), _record(seed=4)
    assert all(np.array_equal(x.run.theta_l, y.run.theta_l) for x, y in zip(a, b, strict=True))
    assert any(not np.array_equal(x.run.theta_l, z.run.theta_l)
               for x, z in zip(a, c, strict=True))


def test_round_trip_through_the_loader(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        "seed: 11\n"
        f"protocol: {json.dumps({k: getattr(SMALL, k) for k in SMALL.__slots__})}\n"
        "conditions:\n"
        "  - id: cond_a\n    normal_force_N: 18.0\n    temperature_C: [25, 30]\n"
        "    lower_friction: {T_sl: 0.245, b_l: 0.0125}\n"
        "    effect: {name: thermal_drift, strength: 0.03}\n"
    )
    generate(spec, tmp_path / "raw", tmp_path / "truth")
    cond = load_condition(tmp_path / "raw" / "cond_a", u_range=(-10.0, 10.0))
    assert cond.info.normal_force_N == 18.0 and cond.info.known == {"k_m": NOMINAL.k_m}
    assert [r.run for r in cond.runs][:3] == ["id_staircase", "id_staircase_neg", "id_const_01"]
    assert len(cond.steady_state_runs) == 4
    truth = json.loads((tmp_path / "truth" / "cond_a.json").read_text())
    assert truth["effect"]["name"] == "thermal_drift"
    assert truth["parameters"]["T_sl"]["value"] == 0.245
    # The oil warms over the runs and carries its temperature into the next run.
    temps = [z[2] for z in truth["final_friction_state"].values()]
    assert temps[-1] > temps[0] > 0.0
    # The truth is kept apart from the logs.
    assert not list((tmp_path / "raw").rglob("*.json"))
    # Regenerating writes the same bytes.
    first = {p.name: p.read_bytes() for p in (tmp_path / "raw" / "cond_a").iterdir()}
    generate(spec, tmp_path / "raw", tmp_path / "truth")
    second = {p.name: p.read_bytes() for p in (tmp_path / "raw" / "cond_a").iterdir()}
    assert first == second


@pytest.mark.parametrize("name", sorted(set(EFFECTS) - {"none"}))
def test_every_effect_changes_the_recorded_motion(name):
    base = _record()
    strength = {"position_friction": 0.2, "frictional_memory": 0.2, "dwell_stiction": 0.3,
                "thermal_drift": 0.05, "string_damping": 0.02, "motor_lag": 0.1,
                "quadratic_drag": 0.005}[name]
    hidden = _record(Effect(name, strength))
    diffs = [np.abs(x.run.theta_l - y.run.theta_l).max() for x, y in zip(base, hidden,
                                                                         strict=True)]
    assert max(diffs) > 0.1  # rad


def test_effect_parameters_reach_the_law():
    params, law = Effect("dwell_stiction", 0.25).apply(NOMINAL)
    assert isinstance(law, ExtendedStribeck)
    assert law.dwell_gain == pytest.approx(0.25 * NOMINAL.T_sl)
    params, law = Effect("string_damping", 0.01).apply(NOMINAL)
    assert params.c_theta == 0.01 and law.memory_tau == 0.0
    with pytest.raises(ValueError, match="unknown effect"):
        Effect("magic", 1.0)


def test_shipped_data_regenerates_byte_for_byte(tmp_path):
    shipped = ROOT / "data" / "raw"
    only = ["F7.5N_25-30C"]  # one condition keeps the suite short; `make data-check` does all
    generate(ROOT / "data" / "virtual_setup.yaml", tmp_path / "raw", tmp_path / "truth", only)

    def digest(folder):
        return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in sorted(folder.rglob("*")) if p.is_file()}

    assert digest(tmp_path / "raw" / only[0]) == digest(shipped / only[0])
