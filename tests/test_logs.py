"""Tests of stickslip.logs: the raw-data format, its loader and writers.

Conditions are built in ``tmp_path`` from a small synthetic generator (encoder-quantised
rotations at 1 kHz, a few seconds each), written with the module's own writers; each rejection
is then provoked by editing one file.
"""

from __future__ import annotations

import dataclasses
import gzip
import math
import pickle
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stickslip import logs
from stickslip.logs import (
    Condition,
    ConditionInfo,
    LoaderSettings,
    LogFormatError,
    Run,
    discover_conditions,
    load_condition,
    write_condition,
    write_run_csv,
)
from stickslip.logs.checks import angle_problems

SETTINGS = LoaderSettings(u_range=(-10.0, 10.0))
FS = 1000.0  # Hz
COUNTS = 2000  # encoder counts per revolution


# -- synthetic data ------------------------------------------------------------------------------
def quantise(theta: np.ndarray, counts: int = COUNTS) -> np.ndarray:
    q = 2 * np.pi / counts
    return np.floor(theta / q) * q


def motion(t: np.ndarray, omega: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Upper disc at constant speed, lower disc lagging with a small torsional oscillation."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi)
    theta_u = omega * t
    theta_l = omega * t - 0.4 + 0.05 * np.sin(3.0 * t + phase)
    return quantise(theta_u), quantise(theta_l)


def steady_run(
    run: str,
    file: str,
    u_c: float,
    *,
    start: str = "rest",
    duration: float = 3.0,
    omega: float = 5.0,
    started_at: str | None = None,
    seed: int = 0,
) -> Run:
    t = np.arange(round(duration * FS) + 1) / FS
    u = np.full_like(t, u_c)
    if start == "spun_up":
        u[t < 1.0] = u_c + 2.0
    theta_u, theta_l = motion(t, omega, seed)
    return Run(
        run=run,
        file=file,
        purpose="steady_state",
        start=start,
        u_c=u_c,
        t=t,
        u=u,
        theta_u=theta_u,
        theta_l=theta_l,
        started_at=started_at,
    )


def identification_run(run: str, file: str, duration: float = 3.0) -> Run:
    t = np.arange(round(duration * FS) + 1) / FS
    u = 0.5 + 0.5 * np.floor(t / 0.5)  # staircase 0.5, 1.0, ... V
    theta_u, theta_l = motion(t, 3.0, seed=1)
    return Run(
        run=run,
        file=file,
        purpose="identification",
        start="rest",
        t=t,
        u=u,
        theta_u=theta_u,
        theta_l=theta_l,
    )


def info(cid: str = "c20N") -> ConditionInfo:
    return ConditionInfo(
        id=cid,
        normal_force_N=20.5,
        temperature_C=(25.0, 30.0),
        lubricant="ondina oil 68",
        known={"k_m": 4.3228},
        notes="synthetic test data",
    )


def default_runs() -> list[Run]:
    # Run ids deliberately not in sorted order: the loader must keep the recorded order.
    return [
        identification_run("r10", "r10.csv"),
        steady_run("r02", "r02.csv", 2.0, started_at="2006-03-14T10:00:00"),
        steady_run(
            "r07",
            "logs/r07.csv.gz",
            1.5,
            start="spun_up",
            omega=8.0,
            seed=2,
            started_at="2006-03-14T10:05:00",
        ),
        steady_run("r01", "r01.csv.gz", 3.0, seed=3, started_at="2006-03-14T10:10:00"),
    ]


@pytest.fixture(scope="session")
def template(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_condition(tmp_path_factory.mktemp("template") / "c20N", info(), default_runs())


@pytest.fixture
def folder(template: Path, tmp_path: Path) -> Path:
    """A fresh copy of the valid default condition, to be edited by one test."""
    return Path(shutil.copytree(template, tmp_path / "c20N"))


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def rejects(folder: Path, *patterns: str) -> LogFormatError:
    with pytest.raises(LogFormatError) as info_:
        load_condition(folder, SETTINGS)
    message = str(info_.value)
    for pattern in patterns:
        assert re.search(pattern, message), f"{pattern!r} not in:\n{message}"
    return info_.value


# -- valid data ----------------------------------------------------------------------------------
def test_valid_condition_round_trips(folder: Path) -> None:
    written = default_runs()
    cond = load_condition(folder, SETTINGS)
    assert isinstance(cond, Condition)
    assert cond.info.id == "c20N" and cond.info.path == folder
    assert cond.info.normal_force_N == 20.5
    assert cond.info.temperature_C == (25.0, 30.0)
    assert cond.info.lubricant == "ondina oil 68"
    assert cond.info.known == {"k_m": 4.3228}
    assert cond.info.notes == "synthetic test data"
    assert [r.run for r in cond.runs] == ["r10", "r02", "r07", "r01"]  # recorded order
    assert [r.order for r in cond.runs] == [1, 2, 3, 4]
    assert [r.run for r in cond.steady_state_runs] == ["r02", "r07", "r01"]
    assert [r.run for r in cond.identification_runs] == ["r10"]
    for got, want in zip(cond.runs, written, strict=True):
        assert (got.file, got.purpose, got.start, got.u_c) == (
            want.file,
            want.purpose,
            want.start,
            want.u_c,
        )
        assert got.started_at == want.started_at
        for c in logs.LOG_COLUMNS:
            np.testing.assert_allclose(getattr(got, c), getattr(want, c), rtol=1e-9, atol=1e-12)
        assert not got.t.flags.writeable
    r = cond.get("r02")
    assert r.n_samples == 3001
    assert r.duration == pytest.approx(3.0)
    assert r.sample_rate == pytest.approx(FS)
    with pytest.raises(KeyError, match="no run 'nope'"):
        cond.get("nope")


def test_plain_and_gzip_logs_read_the_same(tmp_path: Path) -> None:
    run = steady_run("a", "a.csv", 2.0)
    plain = write_run_csv(tmp_path / "a.csv", run.t, run.u, run.theta_u, run.theta_l)
    zipped = write_run_csv(tmp_path / "a.csv.gz", run.t, run.u, run.theta_u, run.theta_l)
    assert gzip.decompress(zipped.read_bytes()) == plain.read_bytes()
    assert plain.read_text().splitlines()[0] == "t,u,theta_u,theta_l"


def test_writers_are_deterministic(tmp_path: Path) -> None:
    a = write_condition(tmp_path / "one" / "c20N", info(), default_runs())
    b = write_condition(tmp_path / "two" / "c20N", info(), default_runs())
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for f in files:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    gz = (a / "r01.csv.gz").read_bytes()
    assert gz[4:8] == b"\x00\x00\x00\x00"  # gzip MTIME = 0
    assert (gz[3] & 0x08) == 0  # no FNAME in the header


def test_summary_table(folder: Path) -> None:
    table = load_condition(folder, SETTINGS).summary()
    assert list(table.columns) == [
        "run",
        "purpose",
        "u_c",
        "start",
        "duration_s",
        "sample_rate_Hz",
        "n_samples",
    ]
    assert list(table["run"]) == ["r10", "r02", "r07", "r01"]
    assert math.isnan(table["u_c"].iloc[0]) and table["u_c"].iloc[1] == 2.0
    np.testing.assert_allclose(table["sample_rate_Hz"], FS)
    assert table["n_samples"].tolist() == [3001] * 4


def test_extra_keys_columns_and_channels_are_kept(tmp_path: Path) -> None:
    base = steady_run("r02", "r02.csv", 2.0)
    run = Run(
        run="r02",
        file="r02.csv",
        purpose="steady_state",
        start="rest",
        u_c=2.0,
        t=base.t,
        u=base.u,
        theta_u=base.theta_u,
        theta_l=base.theta_l,
        channels={"oil_C": np.full(base.n_samples, 26.5)},
        extra={"comment": "warm"},
    )
    meta = dataclasses.replace(info(), extra={"operator": "ann"})
    folder = write_condition(tmp_path / "c20N", meta, [run])
    assert (folder / "runs.csv").read_text().splitlines()[0] == "run,file,purpose,u_c,start,comment"
    cond = load_condition(folder, SETTINGS)
    assert cond.info.extra == {"operator": "ann"}
    r = cond.get("r02")
    assert r.extra == {"comment": "warm"} and r.started_at is None
    np.testing.assert_array_equal(r.channels["oil_C"], 26.5)


def test_settings_as_mapping_and_keywords(folder: Path) -> None:
    by_mapping = load_condition(folder, {"u_range": [-10, 10], "gap_factor": 4.0})
    by_keywords = load_condition(folder, u_range=(-10, 10), min_samples=50)
    assert len(by_mapping.runs) == len(by_keywords.runs) == 4
    with pytest.raises(ValueError, match="unknown loader setting.*gap_factr"):
        LoaderSettings.from_mapping({"u_range": [0, 10], "gap_factr": 3})
    with pytest.raises(ValueError, match="needs u_range"):
        load_condition(folder)
    with pytest.raises(TypeError, match="unknown option"):
        load_condition(folder, SETTINGS, u_rang=(0, 1))
    with pytest.raises(ValueError, match="'u_range'.*u_min < u_max"):
        LoaderSettings(u_range=(5, -5))
    with pytest.raises(ValueError, match="'gap_factor'"):
        LoaderSettings(u_range=(0, 5), gap_factor=0.5)
    assert LoaderSettings.from_mapping(SETTINGS.to_dict()) == SETTINGS


def test_discover_conditions(tmp_path: Path) -> None:
    write_condition(tmp_path / "b", info("b"), default_runs()[:2])
    write_condition(tmp_path / "a", info("a"), default_runs()[:2])
    (tmp_path / "only_runs").mkdir()
    (tmp_path / "only_runs" / "runs.csv").write_text("run,file,purpose,u_c,start\n")
    (tmp_path / "empty").mkdir()
    (tmp_path / ".hidden").mkdir()
    (tmp_path / ".hidden" / "condition.yaml").write_text("id: x\n")
    assert discover_conditions(tmp_path) == ["a", "b", "only_runs"]
    with pytest.raises(FileNotFoundError, match="does not exist"):
        discover_conditions(tmp_path / "nope")


def test_run_invariants() -> None:
    t = np.arange(10.0)
    with pytest.raises(ValueError, match="u_c is required"):
        Run(
            run="x",
            file="x.csv",
            purpose="steady_state",
            start="rest",
            t=t,
            u=t,
            theta_u=t,
            theta_l=t,
        )
    with pytest.raises(ValueError, match="equal lengths"):
        Run(
            run="x",
            file="x.csv",
            purpose="identification",
            start="rest",
            t=t,
            u=t[:5],
            theta_u=t,
            theta_l=t,
        )
    with pytest.raises(ValueError, match="purpose must be one of"):
        Run(run="x", file="x.csv", purpose="ident", start="rest", t=t, u=t, theta_u=t, theta_l=t)


# -- rejections: folder and metadata -------------------------------------------------------------
def test_missing_condition_yaml_and_runs_csv(folder: Path) -> None:
    (folder / "condition.yaml").unlink()
    (folder / "runs.csv").unlink()
    err = rejects(
        folder, r"condition\.yaml: missing; every condition folder needs", r"runs\.csv: missing"
    )
    assert len(err.problems) == 2


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        ("normal_force_N: 20.5\n", "", r"key 'normal_force_N': missing"),
        ("normal_force_N: 20.5", "normal_force_N: -3", r"key 'normal_force_N': must be a positive"),
        ("normal_force_N: 20.5", "normal_force_N: 20 N", r"key 'normal_force_N'.*got '20 N'"),
        ("[25.0, 30.0]", "[25.0]", r"key 'temperature_C': must be a pair \[low, high\]"),
        ("[25.0, 30.0]", "[30.0, 25.0]", r"key 'temperature_C': low 30 > high 25"),
        ("id: c20N", "id: c18N", r"key 'id': is 'c18N' but the folder is named 'c20N'"),
        ("lubricant: ondina oil 68", "lubricant: 68", r"key 'lubricant': must be a non-empty"),
        ("k_m: 4.3228", "km: 4.3228", r"key 'known.km': unknown parameter 'km'; expected one of"),
        ("k_m: 4.3228", "k_m: fast", r"key 'known.k_m': must be a finite number in N m/V"),
        ("k_m: 4.3228", "omega_sl: 1.4", r"key 'known': must fix at least one parameter"),
        ("known:\n  k_m: 4.3228", "known: []", r"key 'known': must be a mapping"),
        ("id: c20N", "id: [c20N", r"condition\.yaml: line \d+: is not valid YAML"),
        ("lubricant: ondina oil 68", "lubricant: ondina oil 68\nangle_zero: index",
         r"key 'angle_zero': must be one of per_run, shared .*got 'index'"),
    ],
)
def test_bad_condition_yaml(folder: Path, old: str, new: str, pattern: str) -> None:
    edit(folder / "condition.yaml", old, new)
    rejects(folder, r"c20N/condition\.yaml: " + pattern.removeprefix(r"condition\.yaml: "))


def test_angle_zero_round_trips(tmp_path: Path) -> None:
    """Where the runs' angles are counted from: written, read back, absent when not given."""
    declared = dataclasses.replace(info(), angle_zero="per_run")
    folder = write_condition(tmp_path / "c20N", declared, default_runs()[:2])
    assert load_condition(folder, SETTINGS).info.angle_zero == "per_run"
    assert "angle_zero" not in load_condition(folder, SETTINGS).info.extra
    plain = write_condition(tmp_path / "p" / "c20N", info(), default_runs()[:2])
    assert load_condition(plain, SETTINGS).info.angle_zero is None


def test_listed_file_missing(folder: Path) -> None:
    (folder / "r02.csv").unlink()
    rejects(folder, r"r02\.csv: listed in runs\.csv row 2 \(run 'r02'\) but does not exist")


def test_unlisted_data_file(folder: Path) -> None:
    (folder / "old_run.csv").write_text("t,u,theta_u,theta_l\n")
    (folder / "logs" / "spare.csv.gz").write_bytes(gzip.compress(b"t\n", mtime=0))
    (folder / "README.md").write_text("not a data file\n")
    rejects(
        folder,
        r"runs\.csv: data files in the folder not listed in runs\.csv: "
        r"logs/spare\.csv\.gz, old_run\.csv",
    )


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        (
            "r02,r02.csv,steady_state",
            "r02,r02.csv,steady-state",
            r"row 2: unknown purpose 'steady-state'; expected one of identification, steady_state",
        ),
        ("2.0,rest", "2.0,standing", r"row 2: unknown start 'standing'; expected one of rest"),
        ("steady_state,2.0,", "steady_state,,", r"row 2: steady_state run without u_c"),
        ("identification,,", "identification,1.0,", r"row 1: identification run with u_c"),
        ("r02,r02.csv", "r10,r02.csv", r"row 2: duplicate run id 'r10' \(already used in row 1"),
        ("r01,r01.csv.gz", "r01,r02.csv", r"row 4: duplicate file 'r02\.csv' \(already listed"),
        ("steady_state,2.0,", "steady_state,2 V,", r"row 2: u_c '2 V' is not a number"),
        ("steady_state,2.0,", "steady_state,12.0,", r"row 2: u_c = 12 V is outside the amp"),
        ("r02.csv,", "r02.txt,", r"row 2: file 'r02\.txt' must end in \.csv or \.csv\.gz"),
        ("r02.csv,", "../r02.csv,", r"row 2: file '\.\./r02\.csv' must be a path inside"),
        (
            "2006-03-14T10:05:00",
            "2006-03-14T09:05:00",
            r"row 3: started_at 2006-03-14T09:05:00 is earlier than in row 2; rows must be in the",
        ),
        ("2006-03-14T10:05:00", "yesterday", r"row 3: started_at 'yesterday' is not an ISO"),
        (
            "r02,r02.csv,steady_state,2.0,rest,",
            "r02,r02.csv,steady_state,2.0,",
            r"row 2: has 5 fields but the header has 6",
        ),
        ("run,file", "id,file", r"header: missing column\(s\) run; found id, file"),
    ],
)
def test_bad_runs_csv_rows(folder: Path, old: str, new: str, pattern: str) -> None:
    edit(folder / "runs.csv", old, new)
    rejects(folder, r"c20N/runs\.csv: " + pattern)


def test_condition_without_steady_state_runs(tmp_path: Path) -> None:
    folder = write_condition(tmp_path / "c20N", info(), [identification_run("r1", "r1.csv")])
    rejects(folder, r"runs\.csv: column 'purpose': the condition has no steady_state runs")


# -- rejections: log contents --------------------------------------------------------------------
def write_log(folder: Path, name: str = "r02.csv", **changes: np.ndarray) -> Path:
    """Overwrite a log of the default condition with r02's data, some columns replaced."""
    run = steady_run("r02", name, 2.0)
    cols = {c: getattr(run, c) for c in logs.LOG_COLUMNS}
    cols.update(changes)
    return write_run_csv(folder / name, **cols)


def test_missing_columns(folder: Path) -> None:
    (folder / "r02.csv").write_text("t,u,theta_upper,theta_l\n0,2,0,0\n")
    rejects(
        folder,
        r"r02\.csv: header: missing column\(s\) theta_u; found t, u, theta_upper, "
        r"theta_l; expected t,u,theta_u,theta_l",
    )


def test_semicolon_separator_hint(folder: Path) -> None:
    (folder / "r02.csv").write_text("t;u;theta_u;theta_l\n0;2;0;0\n")
    rejects(folder, r"r02\.csv: header: missing column.*seems to use ';' as separator")


def test_non_numeric_and_empty_values(folder: Path) -> None:
    path = folder / "r02.csv"
    lines = path.read_text().splitlines()
    lines[18] = lines[18].split(",")[0] + ",2.0 V," + ",".join(lines[18].split(",")[2:])
    lines[40] = ",".join(lines[40].split(",")[:3]) + ","
    path.write_text("\n".join(lines) + "\n")
    rejects(
        folder,
        r"r02\.csv: column 'u': 1 non-numeric value at row 18 \('2\.0 V'\); "
        r"expected plain numbers",
        r"r02\.csv: column 'theta_l': 1 empty cell at row 40",
    )


def test_nan_and_inf(folder: Path) -> None:
    run = steady_run("r02", "r02.csv", 2.0)
    theta_u = run.theta_u.copy()
    theta_u[[99, 199]] = [np.nan, np.inf]
    write_log(folder, theta_u=theta_u)
    rejects(
        folder,
        r"r02\.csv: column 'theta_u': 2 NaN/inf values at rows 100 \('nan'\), "
        r"200 \('inf'\); expected finite numbers",
    )


def test_time_not_strictly_increasing(folder: Path) -> None:
    t = steady_run("r02", "r02.csv", 2.0).t.copy()
    t[500] = t[499]
    write_log(folder, t=t)
    rejects(
        folder,
        r"r02\.csv: column 't': not strictly increasing at row 501 "
        r"\(t=0\.499 after 0\.499\)",
    )


def test_time_gap(folder: Path) -> None:
    t = steady_run("r02", "r02.csv", 2.0).t.copy()
    t[1500:] += 0.25
    write_log(folder, t=t)
    rejects(
        folder,
        r"r02\.csv: column 't': 1 gap in the sampling at row 1501 \(0\.251 s after "
        r"t=1\.499\); the median interval is 0\.001 s.*gap_factor = 5",
    )


def test_gap_factor_is_a_parameter(folder: Path) -> None:
    t = steady_run("r02", "r02.csv", 2.0).t.copy()
    t[1500:] += 0.004  # one interval of 5 ms = 5x the median: not > 5x
    write_log(folder, t=t)
    load_condition(folder, SETTINGS)
    with pytest.raises(LogFormatError, match="gap_factor = 3"):
        load_condition(folder, SETTINGS, gap_factor=3.0)


def test_u_outside_amplifier_range(folder: Path) -> None:
    u = steady_run("r02", "r02.csv", 2.0).u.copy()
    u[100:110] = 12.5
    write_log(folder, u=u)
    rejects(
        folder,
        r"r02\.csv: column 'u': 10 samples outside the amplifier's range u_range = "
        r"\[-10, 10\] V, first at row 101 \(t=0\.1 s\) \(u = 12\.5 V\)",
    )


def test_wrapped_angle(folder: Path) -> None:
    run = steady_run("r02", "r02.csv", 2.0)
    write_log(folder, theta_l=np.mod(run.theta_l, 2 * np.pi))
    rejects(
        folder,
        r"r02\.csv: row \d+ \(t=[\d.]+ s\): theta_l jumps by -6\.2\d+ rad from the "
        r"previous sample \(close to -1 x 2 pi: the angle looks wrapped\)",
    )


def test_wrapped_angle_symmetric_range(folder: Path) -> None:
    run = steady_run("r02", "r02.csv", 2.0)
    write_log(folder, theta_u=np.angle(np.exp(1j * run.theta_u)))  # in [-pi, pi]
    rejects(folder, r"theta_u jumps by -6\.2\d+ rad .*looks wrapped")


def test_wrapped_angle_slow_sampling(tmp_path: Path) -> None:
    """At 20 Hz, 60 rad/s (3 rad/sample) is plausible, but a confined saw-tooth is not."""
    t = np.arange(0, 5.0, 0.05)
    theta = quantise(60.0 * t)
    s = LoaderSettings(u_range=(-10, 10))
    problems = angle_problems("theta_u", t, np.mod(theta, 2 * np.pi), np.diff(t), s)
    assert len(problems) == 1 and "looks wrapped to one turn" in problems[0][1]
    assert angle_problems("theta_u", t, theta, np.diff(t), s) == []


def test_angles_in_degrees_by_speed(folder: Path) -> None:
    run = steady_run("r02", "r02.csv", 2.0)
    write_log(folder, theta_u=np.rad2deg(run.theta_u))
    rejects(
        folder,
        r"r02\.csv: row \d+ \(t=[\d.]+ s\): theta_u implies a speed of 2\d\d\.\d+ "
        r"rad/s .*beyond omega_max_plausible = 100 rad/s; if the angles are in degrees that "
        r"is 5\.\d+ rad/s: convert them with numpy\.deg2rad; its increments are multiples of "
        r"0\.18 = 360/2000",
    )


def test_angles_in_degrees_by_quantum(folder: Path) -> None:
    """A slow run (0.5 rad/s = 29 deg/s) in degrees is caught by its 360/2000 deg quantum."""
    run = steady_run("r02", "r02.csv", 2.0, omega=0.5)
    write_log(folder, theta_l=np.rad2deg(run.theta_l), theta_u=run.theta_u)
    rejects(
        folder,
        r"r02\.csv: column 'theta_l': theta_l looks like degrees: its increments "
        r"are multiples of 0\.18 = 360/2000",
    )
    load_condition(folder, SETTINGS, check_degree_quantum=False)


def test_final_voltage_disagrees_with_u_c(folder: Path) -> None:
    edit(folder / "runs.csv", "steady_state,2.0,", "steady_state,2.5,")
    rejects(
        folder,
        r"r02\.csv: last 10 % \(t >= 2\.7 s\): final voltage \(median of u\) is 2 V "
        r"but runs\.csv row 2 gives u_c = 2\.5 V; expected agreement within u_c_tolerance",
    )


def test_start_disagrees_with_log(folder: Path) -> None:
    edit(folder / "runs.csv", "steady_state,2.0,rest", "steady_state,2.0,spun_up")
    edit(folder / "runs.csv", "steady_state,1.5,spun_up", "steady_state,1.5,rest")
    rejects(
        folder,
        r"r02\.csv: column 'u': runs\.csv row 2 says start = spun_up but u never "
        r"exceeds",
        r"r07\.csv\.gz: column 'u': runs\.csv row 3 says start = rest but u "
        r"exceeds \|u_c\| = 1\.5 V in 1000 samples",
    )


def test_too_short_and_too_few_samples(folder: Path) -> None:
    run = steady_run("r02", "r02.csv", 2.0, duration=0.05)
    write_log(folder, **{c: getattr(run, c) for c in logs.LOG_COLUMNS})
    rejects(
        folder,
        r"r02\.csv: has only 51 samples; expected at least min_samples = 100",
        r"r02\.csv: lasts only 0\.05 s .*expected at least min_duration_s = 1 s",
    )


def test_empty_logs(folder: Path) -> None:
    (folder / "r02.csv").write_text("t,u,theta_u,theta_l\n")
    (folder / "r01.csv.gz").write_bytes(gzip.compress(b"", mtime=0))
    rejects(folder, r"r02\.csv: has a header but no samples", r"r01\.csv\.gz: is empty")


def test_corrupt_gzip(folder: Path) -> None:
    (folder / "r01.csv.gz").write_bytes(b"not gzip at all")
    rejects(folder, r"r01\.csv\.gz: cannot be read as CSV \(gzip\)")


def test_all_problems_reported_at_once(folder: Path) -> None:
    edit(folder / "condition.yaml", "normal_force_N: 20.5", "normal_force_N: 0")
    edit(folder / "runs.csv", "2.0,rest", "2.0,standing")
    (folder / "r10.csv").unlink()
    u = steady_run("r02", "r02.csv", 2.0).u.copy()
    u[5] = 11.0
    write_log(folder, u=u)
    err = rejects(
        folder,
        r"\n  1\. .*normal_force_N",
        r"\n  2\. .*unknown start 'standing'",
        r"\n  3\. .*r10\.csv: listed in runs\.csv row 1",
        r"\n  4\. .*r02\.csv.*u_range",
    )
    assert len(err.problems) == 4
    assert "4 problems" in str(err) and "docs/data-format.md" in str(err)
    assert isinstance(err, ValueError)
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) and again.problems == err.problems


def test_not_a_folder(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="is not a folder"):
        load_condition(tmp_path / "nope", SETTINGS)


# -- properties of the angle checks --------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(
    counts=st.integers(1000, 5000),
    omega=st.floats(-30.0, 30.0),
    fs=st.sampled_from([200.0, 1000.0, 2000.0, 10000.0]),
    offset=st.floats(-1000.0, 1000.0),
)
def test_no_false_alarm_on_radians(counts: int, omega: float, fs: float, offset: float) -> None:
    """Encoder data in rad, 1000-5000 counts/rev, up to 30 rad/s, any offset: no angle problem."""
    t = np.arange(0, 1.0, 1 / fs)
    q = 2 * np.pi / counts
    theta = (np.floor((omega * t + 0.3 * np.sin(7 * t)) / q) + round(offset / q)) * q
    theta = np.array([float(f"{x:.10g}") for x in theta])  # as written and read back
    assert angle_problems("theta_l", t, theta, np.diff(t), SETTINGS) == []


@settings(max_examples=40, deadline=None)
@given(
    counts=st.sampled_from([360, 500, 1000, 1024, 2000, 2048, 4096, 5000]),
    omega=st.floats(0.2, 30.0),
)
def test_degrees_are_caught(counts: int, omega: float) -> None:
    t = np.arange(0, 2.0, 1e-3)
    theta_deg = np.rad2deg(quantise(omega * t, counts))
    theta_deg = np.array([float(f"{x:.10g}") for x in theta_deg])
    problems = angle_problems("theta_u", t, theta_deg, np.diff(t), SETTINGS)
    assert len(problems) == 1 and "degrees" in problems[0][1]


def test_encoder_counting_the_other_way(folder: Path) -> None:
    run = steady_run("r02", "r02.csv", 2.0)
    write_log(folder, theta_l=-run.theta_l)
    rejects(
        folder,
        r"r02\.csv: column 'theta_l': theta_l turns by -1[45]\.\d+ rad over the run, "
        r"against the sign of u_c = 2 V",
    )


def test_noisy_measured_voltage_is_accepted(folder: Path) -> None:
    """Noise on a measured u neither fails the final-voltage check nor passes for a spin-up."""
    u = steady_run("r02", "r02.csv", 2.0).u + np.random.default_rng(5).normal(0, 0.01, 3001)
    write_log(folder, u=u)
    cond = load_condition(folder, SETTINGS)
    np.testing.assert_allclose(cond.get("r02").u, u, rtol=1e-9)


def test_runs_csv_with_bom_crlf_and_spaces(folder: Path) -> None:
    path = folder / "runs.csv"
    text = path.read_text().replace(",", ", ").replace("\n", "\r\n")
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert [r.run for r in load_condition(folder, SETTINGS).runs] == ["r10", "r02", "r07", "r01"]


def test_wrapped_degrees_hint() -> None:
    t = np.arange(0, 2.0, 1e-3)
    theta = np.mod(np.rad2deg(quantise(5.0 * t)), 360.0)
    problems = angle_problems("theta_u", t, theta, np.diff(t), SETTINGS)
    assert "degrees wrapped at 360" in problems[0][1]
