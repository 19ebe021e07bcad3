"""Tests of the experiment tracking (stickslip.report.tracking: summary.csv, its history, provenance
helpers) and of the summary, comparison and provenance sections (stickslip.report.summary), on fake
result documents."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from stickslip.model import NOMINAL
from stickslip.report import NA, RUN_DEPENDENT_CLASS, Report, Section, render_html, slug
from stickslip.report import summary as sm
from stickslip.report import tracking as tr
from stickslip.report.diagrams import OVERLAY_COLORS
from stickslip.results import ORBIT_STICK_SLIP
from stickslip.workflow import folder_checksum

T0 = datetime(2026, 1, 5, 9, 0, tzinfo=UTC)


# -- fake result documents ---------------------------------------------------------------------
def fake_results(name: str, force: float, band=(25.0, 30.0), *, seed: int = 0,
                 verdict: list[str] | None = None, hopf: bool = True) -> tr.ConditionResults:
    """Result documents of the shapes the stages write, with values drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    value = {k: float(rng.uniform(0.01, 1.0)) for k in ("J_u", "T_sl", "T_cl", "b_l")}
    params = {"name": name, "parameters": {
        "k_m": {"value": 4.3228, "unit": "N m/V", "status": "known"},
        **{k: {"value": v, "unit": "", "status": "per condition" if k != "J_u" else "shared",
               "standard_error": v / 20, "ci95": [v - 1.96 * v / 20, v + 1.96 * v / 20]}
           for k, v in value.items()},
        "c_theta": {"value": 0.0, "unit": "N m s/rad", "status": "fixed"}}}
    u_h = sorted(rng.uniform(0.1, 3.0, 2)) if hopf else [None, None]
    e_model = float(rng.uniform(1.0, 4.0)) if hopf else None
    return tr.ConditionResults(
        record={"condition": name, "valid": True, "checksum": hashlib.sha256(
            f"{name}{seed}".encode()).hexdigest(), "info": {
            "normal_force_N": force, "temperature_C": list(band)}},
        params=params,
        thresholds={"u_E": {"value": float(rng.uniform(0.1, 0.2)), "unit": "V"},
                    "u_h1": {"value": u_h[0], "unit": "V"},
                    "u_h2": {"value": u_h[1], "unit": "V"}},
        points={"E": {"u_c": e_model, "omega_l": 10.0 if hopf else None}},
        experiment={"no_vibration_above": {"value": 3.8, "lower_bound": 3.4,
                                           "upper_bound": 3.8} if hopf else {
            "value": None, "lower_bound": None, "upper_bound": None}},
        discrepancy=None if verdict is None else {"verdict": verdict,
                                                  "summary": f"{name} is {verdict[0]}."},
    )


def three_conditions(**kw) -> dict[str, tr.ConditionResults]:
    return {"F20N_25-30C": fake_results("F20N_25-30C", 20.0, seed=1, **kw),
            "F7N_25-30C": fake_results("F7N_25-30C", 7.0, seed=2, hopf=False, **kw),
            "F20N_17-22C": fake_results("F20N_17-22C", 20.0, (17.0, 22.0), seed=3, **kw)}


def write_documents(root: Path, results: dict[str, tr.ConditionResults]) -> dict[str, list]:
    """The fake documents as files results/conditions/<condition>/<stage>.json under ``root``."""
    files: dict[str, list] = {k: [] for k in ("records", "params", "thresholds", "points",
                                              "experiments", "discrepancies")}
    for name, r in results.items():
        folder = root / name
        folder.mkdir(parents=True)
        for key, doc, file in (("records", r.record, "ingest.json"),
                               ("params", r.params, "params.json"),
                               ("thresholds", r.thresholds, "thresholds.json"),
                               ("points", r.points, "points.json"),
                               ("experiments", r.experiment, "experiment_summary.json"),
                               ("discrepancies", r.discrepancy, "discrepancy.json")):
            if doc is not None:
                (folder / file).write_text(json.dumps(doc))
                files[key].append(folder / file)
    return files


# -- summary.csv -------------------------------------------------------------------------------
def test_summary_rows_columns_and_order():
    results = three_conditions()
    summary = tr.summary_frame(results)
    # sorted by normal force, then temperature band
    assert list(summary["condition"]) == ["F7N_25-30C", "F20N_17-22C", "F20N_25-30C"]
    columns = list(summary.columns)
    assert columns[:5] == list(tr.LEADING_COLUMNS)
    assert columns[-len(tr.TRAILING_COLUMNS):] == list(tr.TRAILING_COLUMNS)
    # every parameter with an interval, in params.json order; known and fixed ones left out
    assert columns[5:-len(tr.TRAILING_COLUMNS)] == [
        f"{k}{s}" for k in ("J_u", "T_sl", "T_cl", "b_l") for s in ("", "_ci95_low",
                                                                     "_ci95_high")]
    row = summary.set_index("condition").loc["F20N_25-30C"]
    doc = results["F20N_25-30C"]
    assert row["data_checksum"] == doc.record["checksum"]
    assert float(row["T_sl"]) == pytest.approx(doc.params["parameters"]["T_sl"]["value"],
                                               rel=1e-9)
    assert float(row["T_sl_ci95_high"]) == pytest.approx(
        doc.params["parameters"]["T_sl"]["ci95"][1], rel=1e-9)
    assert float(row["u_h2_V"]) == pytest.approx(doc.thresholds["u_h2"]["value"], rel=1e-9)
    assert float(row["E_model_V"]) == pytest.approx(doc.points["E"]["u_c"], rel=1e-9)
    assert (row["E_experiment_low_V"], row["E_experiment_high_V"]) == ("3.4", "3.8")
    assert row["temperature_low_C"] == "25" and row["normal_force_N"] == "20"
    absent = summary.set_index("condition").loc["F7N_25-30C"]
    assert absent["u_h1_V"] == absent["E_model_V"] == absent["E_experiment_V"] == ""
    # no discrepancy stage: the verdict is empty (not computed)
    assert set(summary["verdict"]) == {""}


def test_summary_csv_is_byte_reproducible(tmp_path):
    results = three_conditions(verdict=["frictional_memory", "hysteresis"])
    a = tr.write_summary(tr.summary_frame(results), tmp_path / "a.csv").read_bytes()
    shuffled = dict(reversed(list(results.items())))
    b = tr.write_summary(tr.summary_frame(shuffled), tmp_path / "b.csv").read_bytes()
    assert a == b
    assert b"\r" not in a and a.endswith(b"\n")
    back = tr.read_summary(tmp_path / "a.csv")
    assert back.equals(tr.summary_frame(results))
    assert set(back["verdict"]) == {"frictional_memory;hysteresis"}


@pytest.mark.parametrize("verdict", [[], [""], "", [1], ["a;b"], None])
def test_verdict_must_be_a_list_of_labels(verdict):
    with pytest.raises(ValueError, match="discrepancy.json: 'verdict' must be"):
        tr.verdict_text({"verdict": verdict}, "results/x/discrepancy.json")


def test_invalid_conditions_have_no_row():
    bad = fake_results("x", 1.0)
    bad = tr.ConditionResults(**{**{k: getattr(bad, k) for k in (
        "params", "thresholds", "points", "experiment")}, "record": {"valid": False}})
    with pytest.raises(ValueError, match="condition x: ingest record is not valid"):
        tr.summary_row("x", bad)


def test_collect_results_with_and_without_discrepancy(tmp_path):
    files = write_documents(tmp_path / "without", three_conditions())
    assert files["discrepancies"] == []
    results = tr.collect_results(*(files[k] for k in ("records", "params", "thresholds",
                                                      "points", "experiments")))
    assert set(results) == set(three_conditions())
    assert all(r.discrepancy is None for r in results.values())

    files = write_documents(tmp_path / "with", three_conditions(verdict=["none"]))
    results = tr.collect_results(*(files[k] for k in ("records", "params", "thresholds",
                                                      "points", "experiments",
                                                      "discrepancies")))
    assert set(tr.summary_frame(results)["verdict"]) == {"none"}
    with pytest.raises(ValueError, match="the discrepancy files do not cover"):
        tr.collect_results(*(files[k] for k in ("records", "params", "thresholds", "points",
                                                "experiments")), files["discrepancies"][:1])
    with pytest.raises(ValueError, match="the params files do not cover"):
        tr.collect_results(files["records"], files["params"][1:], files["thresholds"],
                           files["points"], files["experiments"])


# -- the history -------------------------------------------------------------------------------
def test_history_appends_only_changes_and_keeps_old_bytes(tmp_path):
    path = tmp_path / "history.csv"
    first = tr.summary_frame(three_conditions())
    assert tr.append_history(first, path, now=T0) == 1
    old = path.read_bytes()
    history = tr.read_history(path)
    assert tuple(history.columns) == tr.HISTORY_COLUMNS
    assert len(history) == first.size  # every cell of every row
    # the same summary again: nothing appended, the file untouched
    assert tr.append_history(first, path, now=T0) is None
    assert path.read_bytes() == old
    # one condition's results change: only its row is appended, the old bytes stay first
    second = first.copy()
    second.loc[second["condition"] == "F7N_25-30C", "T_sl"] = "0.5"
    assert tr.append_history(second, path, now=T0) == 2
    new = path.read_bytes()
    assert new.startswith(old)
    history = tr.read_history(path)
    appended = history[history["entry"] == 2]
    assert set(appended["condition"]) == {"F7N_25-30C"}
    assert len(appended) == len(first.columns)
    assert tr.latest_rows(history)["F7N_25-30C"]["T_sl"] == "0.5"
    assert not list(tmp_path.glob(".history.csv.*"))  # no temporary file left
    (tmp_path / "plain.txt").write_text("")
    assert path.stat().st_mode == (tmp_path / "plain.txt").stat().st_mode  # usual permissions


def test_history_refuses_foreign_or_truncated_files(tmp_path):
    summary = tr.summary_frame(three_conditions())
    foreign = tmp_path / "foreign.csv"
    foreign.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a summary history: expected the columns"):
        tr.append_history(summary, foreign)
    truncated = tmp_path / "truncated.csv"
    tr.append_history(summary, truncated, now=T0)
    truncated.write_bytes(truncated.read_bytes()[:-3])
    with pytest.raises(ValueError, match="last line is incomplete"):
        tr.append_history(summary.assign(T_sl="1"), truncated)


def test_changes_since_the_last_run_on_other_data(tmp_path):
    path = tmp_path / "history.csv"
    data_a = tr.summary_frame(three_conditions())
    tr.append_history(data_a, path, now=T0)
    assert tr.changes_since_other_data(data_a, tr.read_history(path)).empty

    # new data for one condition (new checksum, new values)
    data_b = data_a.copy()
    cond = data_b["condition"] == "F20N_25-30C"
    data_b.loc[cond, "data_checksum"] = "b" * 64
    old_value = float(data_b.loc[cond, "T_sl"].iloc[0])
    data_b.loc[cond, "T_sl"] = tr.number_text(old_value + 0.25)
    tr.append_history(data_b, path, now=T0)
    # the same data again with changed results (new code): not a reference for "other data"
    data_c = data_b.copy()
    data_c.loc[cond, "b_l"] = "0.125"
    tr.append_history(data_c, path, now=T0)

    changes = tr.changes_since_other_data(data_c, tr.read_history(path))
    assert set(changes["condition"]) == {"F20N_25-30C"}
    by_column = changes.set_index("column")
    assert set(by_column.index) == {"data_checksum", "T_sl", "b_l"}
    assert by_column.loc["T_sl", "change"] == pytest.approx(0.25, rel=1e-6)
    assert pd.isna(by_column.loc["data_checksum", "change"])
    assert set(changes["entry"]) == {1}
    assert set(changes["previous_checksum"]) == {data_a.loc[cond, "data_checksum"].iloc[0]}


# -- provenance helpers ------------------------------------------------------------------------
def test_file_checksums_grouped_by_condition(tmp_path):
    raw = tmp_path / "raw"
    for name, files in {"A": {"x.csv": b"1,2\n", "y.csv": b"3\n"}, "B": {"z.csv": b""}}.items():
        (raw / name).mkdir(parents=True)
        for file, data in files.items():
            (raw / name / file).write_bytes(data)
    paths = sorted(raw.rglob("*.csv"), reverse=True)
    grouped = tr.checksums_by_condition(paths, {"A": raw / "A", "B": raw / "B"})
    assert list(grouped) == ["A", "B"]
    a = grouped["A"]
    assert [Path(f).name for f in a["file"]] == ["x.csv", "y.csv"]
    assert list(a["bytes"]) == [4, 2]
    assert a["sha256"].iloc[0] == hashlib.sha256(b"1,2\n").hexdigest()
    # the folder checksum of the ingest record is built from the same per-file digests
    digest = hashlib.sha256()
    for f, sha in zip(a["file"], a["sha256"], strict=True):
        digest.update(Path(f).name.encode() + b"\0" + bytes.fromhex(sha))
    assert digest.hexdigest() == folder_checksum(raw / "A")
    with pytest.raises(ValueError, match="in none of the condition folders"):
        tr.checksums_by_condition(paths, {"A": raw / "A"})


def write_benchmark(path: Path, *rows: tuple[float, float, float]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["s\th:m:s\tmax_rss\tmax_vms\tcpu_time"]
    lines += [f"{s}\t0:00:01\t{rss}\tNA\t{cpu}" for s, rss, cpu in rows]
    path.write_text("\n".join(lines) + "\n")


def test_stage_times_from_benchmark_files(tmp_path):
    out = tmp_path / "benchmarks" / "out"
    write_benchmark(out / "fit.tsv", (10.0, 100.0, 9.0))
    write_benchmark(out / "analyse" / "A.tsv", (2.0, 50.0, 1.0))
    write_benchmark(out / "analyse" / "B.tsv", (3.0, 80.0, 2.0), (5.0, 60.0, 4.0))  # repeats
    write_benchmark(out / "analyse" / "gone.tsv", (100.0, 1.0, 1.0))  # stale condition
    patterns = {"fit": "benchmarks/out/fit.tsv",
                "analyse": "benchmarks/out/analyse/{condition}.tsv",
                "never_ran": "benchmarks/out/never_ran/{condition}.tsv"}
    times = tr.stage_times(patterns, {"fit": "identify", "analyse": "experiment"},
                           known={"condition": ["A", "B"]}, root=tmp_path)
    assert list(times["rule"]) == ["fit", "analyse"]
    row = times.set_index("rule").loc["analyse"]
    assert row["stage"] == "experiment" and row["jobs"] == 2
    assert row["wall time [s]"] == pytest.approx(2.0 + (3.0 + 5.0) / 2)
    assert row["CPU time [s]"] == pytest.approx(1.0 + 3.0)
    assert row["max RSS [MB]"] == pytest.approx(70.0)
    everything = tr.stage_times(patterns, {}, root=tmp_path).set_index("rule")
    assert everything.loc["analyse", "jobs"] == 3


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_git_commit(tmp_path):
    assert tr.git_commit(tmp_path) == "unknown"

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c",
                        "user.email=t@example.org", *args], check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "f.txt").write_text("1")
    git("add", "f.txt")
    git("commit", "-q", "-m", "one")
    commit = tr.git_commit(tmp_path)
    assert re.fullmatch(r"[0-9a-f]{40}", commit)
    (tmp_path / "f.txt").write_text("2")
    assert tr.git_commit(tmp_path) == commit + tr.DIRTY


def test_software_versions():
    versions = tr.software_versions(("stickslip", "surely-not-a-package-xyz"))
    assert versions["python"].count(".") == 2
    assert versions["stickslip"] and versions["surely-not-a-package-xyz"] == "not installed"


# -- the summary section -----------------------------------------------------------------------
def test_interval_and_bracket_texts():
    row = {"p": "0.3", "p_ci95_low": "0.25", "p_ci95_high": "0.35", "q": "2",
           "q_ci95_low": "1", "q_ci95_high": "4", "r": "", "s": "5",
           "E_experiment_low_V": "3.4", "E_experiment_high_V": "3.8", "E_experiment_V": "3.8"}
    assert sm.with_interval(row, "p") == "0.3 ±\u00a00.05"
    assert sm.with_interval(row, "q") == "2 [1,\u00a04]"
    assert sm.with_interval(row, "r") is None and sm.with_interval(row, "s") == "5"
    assert sm.bracket_text(row) == "(3.4, 3.8]"
    assert sm.bracket_text({"E_experiment_V": "", "E_experiment_low_V": ""}) is None
    assert sm.band_text("25", "30") == "25–30" and sm.band_text("20", "20") == "20"
    assert sm.verdict_labels("frictional_memory;none") == "frictional memory, none"
    assert sm.verdict_labels("") is None


def test_summary_section_without_discrepancy():
    summary = tr.summary_frame(three_conditions())
    section = sm.summary_section(summary, {}, tr.changes_since_other_data(
        summary, tr.read_history("/nonexistent/history.csv")))
    html = "\n".join(section.blocks)
    assert section.anchor == "summary"
    assert "the discrepancy stage is not computed yet" in html
    table = first_table(html)
    assert list(table["condition"]) == list(summary["condition"])
    assert set(table["verdict"]) == {NA}
    assert "T_sl [N m]" in table.columns and "b_l [N m s/rad]" in table.columns
    for name in summary["condition"]:
        assert f'<a href="#data-{slug(name)}">{name}</a>' in html
    (changes,) = section.subsections
    assert "No earlier run on different data" in changes.blocks[0]


def first_table(html: str) -> pd.DataFrame:
    """The first table of ``html`` as text cells (tags stripped, entities unescaped)."""
    import html as htmllib

    def text(cell: str) -> str:
        return htmllib.unescape(re.sub(r"<[^>]+>", "", cell))

    table = html[html.index("<table"):html.index("</table>")]
    head = [text(c) for c in re.findall(r"<th>(.*?)</th>", table)]
    rows = [[text(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]
            for row in re.findall(r"<tr>(.*?)</tr>", table.split("</thead>")[1])]
    return pd.DataFrame(rows, columns=head)


def test_summary_section_with_discrepancy_and_changes(tmp_path):
    results = three_conditions(verdict=["frictional_memory"])
    summary = tr.summary_frame(results)
    path = tmp_path / "history.csv"
    tr.append_history(summary.assign(data_checksum="0" * 64, u_E_V="0.5"), path, now=T0)
    tr.append_history(summary, path, now=T0)
    history = tr.read_history(path)
    changes = tr.changes_since_other_data(summary, history)
    discrepancies = {n: r.discrepancy for n, r in results.items()}
    section = sm.summary_section(summary, discrepancies, changes,
                                 history_entries=history["entry"].nunique())
    html = "\n".join(section.blocks)
    assert "not computed" not in html
    table = first_table(html)
    assert set(table["verdict"]) == {"frictional memory"}
    for name in results:
        assert f"<li>{name}: {name} is frictional_memory.</li>" in html
    assert "(2 entries so far)" in html
    changed = "\n".join(section.subsections[0].blocks)
    assert "Changed values" in changed and "u_E_V" in changed and "entry 1 (" in changed


def test_summary_section_renders_with_resolving_links():
    summary = tr.summary_frame(three_conditions())
    data = Section("Measured data", anchor="data", subsections=tuple(
        Section(f"Condition: {n}", anchor=f"data-{slug(n)}") for n in summary["condition"]))
    section = sm.summary_section(summary, {}, tr.changes_since_other_data(
        summary, tr.read_history("/nonexistent")))
    html = render_html(Report("t", (section, data)))
    assert 'href="#summary-changes"' in html
    with pytest.raises(ValueError, match="links to anchors that no section has"):
        render_html(Report("t", (section,)))


def test_empty_summary():
    section = sm.summary_section(tr.summary_frame({}), {}, pd.DataFrame())
    assert "No valid condition" in section.blocks[0]


# -- comparison ------------------------------------------------------------------------------
def test_trend():
    assert sm.trend([1, 2, 3], [1.0, 2.0, 5.0]) == "increases"
    assert sm.trend([3, 1, 2], [1.0, 3.0, 2.0]) == "decreases"
    assert sm.trend([1, 2, 3], [1.0, 3.0, 2.0]) == "not monotonic"
    assert sm.trend([1, 2], [1.0, 1.0]) == "constant"
    assert sm.trend([1, 2, 3], [None, 1.0, 2.0]) == "increases (2 of 3 conditions)"
    assert sm.trend([1, 2], [None, 1.0]) == "fewer than 2 values"


def test_series_of_the_conditions():
    summary = tr.summary_frame(three_conditions())
    series = {(s.varied, s.fixed): s for s in sm.series_of(summary)}
    assert set(series) == {("normal force", "25–30 °C"), ("temperature", "20 N")}
    force = series["normal force", "25–30 °C"]
    assert force.conditions == ("F7N_25-30C", "F20N_25-30C") and force.values == (7.0, 20.0)
    assert series["temperature", "20 N"].values == (19.5, 27.5)
    table = sm.series_table(force, summary).set_index("quantity")
    assert table.loc["E model [V]", "along increasing normal force"] == (
        "fewer than 2 values")  # F7N has no fold E
    rows = summary.set_index("condition")
    b_l = [float(rows.loc[n, "b_l"]) for n in force.conditions]
    assert table.loc["b_l [N m s/rad]", "along increasing normal force"] == (
        "increases" if b_l[1] > b_l[0] else "decreases")


def fake_compared(scale: float, experiment: bool = True) -> sm.ComparedCondition:
    u = np.linspace(0.2, 3.0, 8)
    eq = pd.DataFrame({"branch": "e2", "kind": "equilibrium", "u_c": u, "omega_max": 3 * u,
                       "omega_min": 3 * u, "omega_eq": 3 * u, "period": np.nan,
                       "stable": u > 1.5, "max_abs_multiplier": np.nan, "orbit": "",
                       "label": ""})
    orbit = pd.DataFrame({"branch": "p1", "kind": "periodic", "u_c": u[:5],
                          "omega_max": scale * (u[:5] + 1), "omega_min": 0.0,
                          "omega_eq": np.nan, "period": 10 / u[:5], "stable": True,
                          "max_abs_multiplier": 0.5, "orbit": ORBIT_STICK_SLIP, "label": ""})
    table = pd.concat([eq, orbit], ignore_index=True)
    measured = pd.DataFrame({"u_c": [0.5, 2.5], "regime": ["stick_slip", "equilibrium"],
                             "omega_mean": [1.0, 7.5], "omega_max": [4.0, 7.6],
                             "omega_min": [0.0, 7.4], "period": [12.0, np.nan]})
    return sm.ComparedCondition(NOMINAL.replace(b_l=0.01 * scale), table,
                                {"E": {"u_c": 1.4, "omega_l": scale * 2.4}},
                                measured if experiment else None)


def test_plot_conditions_overlays_measurements_in_the_conditions_colours():
    conditions = {"a": fake_compared(1.0), "b": fake_compared(2.0, experiment=False)}
    rng = np.random.default_rng(0)
    samples = pd.DataFrame({"condition": ["a"] * 20 + ["b"] * 20,
                            "omega_l": rng.uniform(-5, 20, 40),
                            "T_fl_measured": rng.uniform(0.05, 0.3, 40)})
    fig = sm.plot_conditions(conditions, samples, title="t")
    assert isinstance(fig, Figure)
    ax_f, ax_d, ax_p = fig.axes[:3]
    for ax, (x_unit, y_unit) in zip((ax_f, ax_d, ax_p), (("rad/s", "N m"), ("V", "rad/s"),
                                                          ("V", "s")), strict=True):
        assert ax.get_xlabel().endswith(f"[{x_unit}]") and ax.get_ylabel().endswith(
            f"[{y_unit}]")
    dots = [line for line in ax_f.get_lines() if line.get_marker() == "."]
    assert [d.get_color() for d in dots] == list(OVERLAY_COLORS[:2])
    assert all((d.get_xdata() > 0).all() for d in dots)
    assert sum(len(d.get_xdata()) for d in dots) == int((samples["omega_l"] > 0).sum())
    crosses = [line for line in ax_d.get_lines() if line.get_marker() == "x"]
    circles = [line for line in ax_d.get_lines() if line.get_marker() == "o"
               and line.get_fillstyle() == "none"]
    assert [c.get_color() for c in crosses] == [OVERLAY_COLORS[0]]  # b has no experiment
    assert sorted(np.concatenate([c.get_ydata() for c in circles])) == [0.0, 4.0]
    (legend,) = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert {"a", "b", "measured friction", "experiment: constant velocity"} <= set(labels)


def test_comparison_section(tmp_path):
    results = three_conditions()
    summary = tr.summary_frame(results)
    conditions = {n: fake_compared(1.0 + i) for i, n in enumerate(summary["condition"])}
    overview = tmp_path / "overview.png"
    sm.plot_conditions(conditions, None).savefig(overview)
    section = sm.comparison_section(conditions, None, summary, overview)
    assert section.anchor == "comparison"
    assert [s.title for s in section.subsections] == [
        "Normal force series at 25–30 °C", "Temperature series at 20 N"]
    images = [b for s in (section, *section.subsections) for b in s.blocks if "<img" in b]
    assert len(images) == 3
    assert "Trends along increasing temperature" in "".join(section.subsections[1].blocks)
    empty = sm.comparison_section({}, None, tr.summary_frame({}), overview)
    assert "No valid condition" in "".join(empty.blocks)


def test_load_compared(tmp_path):
    for name, scale in (("b", 1.0), ("a", 2.0)):
        c = fake_compared(scale)
        folder = tmp_path / name
        folder.mkdir()
        c.table.to_csv(folder / "continuation.csv", index=False)
        (folder / "points.json").write_text(json.dumps(c.points))
        (folder / "params.json").write_text(json.dumps(c.params.to_dict()))
        c.experiment.to_csv(folder / "experiment.csv", index=False)
    files = {k: sorted(tmp_path.glob(f"*/{k}")) for k in ("params.json", "points.json",
                                                            "experiment.csv")}
    loaded = sm.load_compared(files["params.json"], files["points.json"],
                              files["experiment.csv"], order=["b", "a"])
    assert list(loaded) == ["b", "a"]
    assert loaded["a"].params.b_l == pytest.approx(0.02) and loaded["a"].params.name == "a"
    assert loaded["b"].points["E"]["u_c"] == 1.4
    with pytest.raises(ValueError, match="does not name the conditions"):
        sm.load_compared(files["params.json"], files["points.json"], [], order=["a"])


# -- provenance section ------------------------------------------------------------------------
def test_provenance_section(tmp_path):
    records = [{"condition": "A", "valid": True, "checksum": "c" * 64,
                "folder": str(tmp_path / "A")},
               {"condition": "B", "valid": False, "checksum": "d" * 64,
                "folder": str(tmp_path / "B")}]
    (tmp_path / "A").mkdir()
    (tmp_path / "A" / "runs.csv").write_text("run\n")
    checksums = tr.checksums_by_condition([tmp_path / "A" / "runs.csv"],
                                          {r["condition"]: r["folder"] for r in records})
    times = pd.DataFrame([{"stage": "identify", "rule": "identify_models", "jobs": 1,
                           "wall time [s]": 12.5, "CPU time [s]": 11.0, "max RSS [MB]": 800.0}])
    section = sm.provenance_section(
        records=records, checksums=checksums, config={"data": {"raw": "data/raw"}},
        software={"stickslip": "1.2.3", "snakemake": "9.0"}, commit="a" * 40 + tr.DIRTY,
        times=times)
    html = render_html(Report("t", (section,)))
    assert [s.anchor for s in section.subsections] == [
        "provenance-software", "provenance-inputs", "provenance-config", "provenance-times"]
    assert "a" * 12 + tr.DIRTY in html and "a" * 40 + tr.DIRTY in html
    assert "c" * 64 in html and "rejected" in html and f"folders of {tmp_path}." in html
    assert hashlib.sha256(b"run\n").hexdigest() in html
    assert "<code>" not in section.subsections[2].blocks[0]
    assert "data.raw" in "".join(section.subsections[2].blocks)
    timing = "".join(section.subsections[3].blocks)
    assert f'<div class="{RUN_DEPENDENT_CLASS}">' in timing and "identify_models" in timing
    none = sm.provenance_section(records=[], checksums={}, config={}, software={},
                                 commit="unknown", times=pd.DataFrame())
    assert "No benchmark file found" in "".join(none.subsections[3].blocks)
