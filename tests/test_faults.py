"""The fault catalogue: one test per case of the README's fault table; each asserts the message
(file, row/key, what to fix) and that nothing valid was lost or changed.

The table is the README's section "Faults and what happens"; a test named there must exist here
(the first section). Sections of this file:

- the loader (``stickslip.logs.load_condition``): a condition folder with one fault beside an
  untouched one; the faulty condition is rejected with exactly that problem, the other loads
  unchanged, and doing what the message says makes the faulty one load as before;
- the summary history (``stickslip.report.tracking`` and ``workflow/scripts/build_summary*.py``, run
  as Snakemake runs them, with a stand-in for its ``snakemake`` object): a damaged
  ``results/summary_history.csv`` keeps its bytes, ``summary.csv`` and the report's summary
  are still made, the job's log and the section name the file, the line and what to do;
- the configuration (``stickslip.config.check_config``, which ``workflow/rules/common.smk``
  calls when the workflow starts; ``test_workflow.py`` holds that it does): a config the schema
  accepts but that cannot work is refused naming every key.

Workflow-level cases (several conditions through the pipeline) belong in a section of their own,
appended at the end. Every case here works on small synthetic folders in ``tmp_path`` (three runs
of 1.5 s at 200 Hz per condition) and takes well under a second.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import logging
import os
import re
import runpy
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml
from markupsafe import escape

from stickslip.config import check_config, config_problems
from stickslip.logs import (
    ConditionInfo,
    LoaderSettings,
    LogFormatError,
    Problem,
    Run,
    discover_conditions,
    load_condition,
    write_condition,
    write_run_csv,
)
from stickslip.report import Section, with_failures
from stickslip.report.tracking import ConditionResults, summary_row
from stickslip.workflow import (
    FAILED,
    SKIPPED,
    failure_of,
    run_condition_job,
    split_failed,
    status_document,
)

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "workflow" / "scripts"
SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"
SETTINGS = LoaderSettings(u_range=(-10.0, 10.0))
FS = 200.0  # Hz
COUNTS = 2000  # encoder counts per revolution


# =============================================================================================
# The catalogue itself
# =============================================================================================
def test_the_readme_table_names_tests_of_this_file() -> None:
    """Every test the README's fault table names exists: here, or in the test module it names
    (``test_identify.py::test_...``; a renamed test breaks the row)."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Faults and what happens", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    named = {m for row in rows[1:] for m in re.findall(r"`((?:test_\w+\.py::)?test_\w+)`", row)}
    assert len(rows) > 10 and named
    missing = []
    for name in named:
        module, _, test = name.rpartition("::")
        where = runpy.run_path(str(REPO / "tests" / module)) if module else globals()
        if test not in where:
            missing.append(name)
    assert not missing, sorted(missing)


# =============================================================================================
# The loader
# =============================================================================================
def _run(run: str, file: str, u_c: float | None, start: str = "rest", seed: int = 0) -> Run:
    """A short run in radians from a 2000-count encoder: a staircase (u_c None) or a steady
    state at u_c, from rest or after a spin-up."""
    t = np.arange(round(1.5 * FS) + 1) / FS
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi)
    q = 2 * np.pi / COUNTS
    theta_u = np.floor(3.0 * t / q) * q
    theta_l = np.floor((3.0 * t - 0.4 + 0.05 * np.sin(3.0 * t + phase)) / q) * q
    if u_c is None:
        u = 0.5 + 0.5 * np.floor(t / 0.5)
    else:
        u = np.full_like(t, u_c)
        if start == "spun_up":
            u[t < 0.5] = u_c + 2.0
    return Run(run=run, file=file, purpose="steady_state" if u_c is not None else
               "identification", start=start, u_c=u_c, t=t, u=u, theta_u=theta_u,
               theta_l=theta_l)


def _condition(folder: Path, force: float) -> Path:
    info = ConditionInfo(id=folder.name, normal_force_N=force, temperature_C=(25.0, 30.0),
                         lubricant="ondina oil 68", known={"k_m": 4.3228})
    runs = [_run("r01", "r01.csv", None), _run("r02", "r02.csv", 1.5, seed=1),
            _run("r03", "logs/r03.csv.gz", 2.0, "spun_up", seed=2)]
    return write_condition(folder, info, runs)


def snapshot(folder: Path, settings: LoaderSettings = SETTINGS) -> dict:
    """What the loader gives for a folder: metadata and every run's arrays."""
    cond = load_condition(folder, settings)
    i = cond.info
    return {"info": (i.id, i.normal_force_N, i.temperature_C, i.lubricant, i.known, i.notes),
            "runs": {r.run: (r.file, r.purpose, r.start, r.u_c, r.order,
                             {k: getattr(r, k).copy() for k in ("t", "u", "theta_u", "theta_l")},
                             {k: v.copy() for k, v in r.channels.items()}) for r in cond.runs}}


def assert_same(a: dict, b: dict) -> None:
    assert a["info"] == b["info"]
    assert a["runs"].keys() == b["runs"].keys()
    for name, (*meta_a, arrays_a, channels_a) in a["runs"].items():
        *meta_b, arrays_b, channels_b = b["runs"][name]
        assert meta_a == meta_b, name
        assert arrays_a.keys() == arrays_b.keys() and channels_a.keys() == channels_b.keys()
        for key in arrays_a:
            np.testing.assert_array_equal(arrays_a[key], arrays_b[key], err_msg=name)


class Lab:
    """``raw/`` with two valid conditions: ``bad`` (c20N) gets the fault, ``good`` (c18N) is
    never touched; ``before`` holds what the loader gave for each before the fault."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.raw = root / "raw"
        self.bad = _condition(self.raw / "c20N", 20.5)
        self.good = _condition(self.raw / "c18N", 18.0)
        self.before = {p.name: snapshot(p) for p in (self.bad, self.good)}
        self.good_bytes = _tree_bytes(self.good)

    def rejected(self, settings: LoaderSettings = SETTINGS) -> Problem:
        """The faulty condition's only problem; the other condition loads unchanged."""
        with pytest.raises(LogFormatError) as info:
            load_condition(self.bad, settings)
        err = info.value
        assert len(err.problems) == 1, str(err)  # nothing else of the folder is blamed
        assert str(err.problems[0]) in str(err)
        self.assert_good_unchanged()
        return err.problems[0]

    def assert_good_unchanged(self) -> None:
        assert _tree_bytes(self.good) == self.good_bytes
        assert_same(snapshot(self.good), self.before["c18N"])

    def assert_bad_loads_as_before(self, settings: LoaderSettings = SETTINGS) -> None:
        assert_same(snapshot(self.bad, settings), self.before["c20N"])


def _tree_bytes(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def lab(tmp_path: Path) -> Lab:
    return Lab(tmp_path)


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _write_lines(path: Path, lines: list[str]) -> None:
    path.write_text("\n".join(lines) + "\n")


def _set_cell(path: Path, row: int, column: str, value: str) -> None:
    """Replace one cell of a plain log (``row`` counted from 1 after the header)."""
    lines = _lines(path)
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value
    lines[row] = ",".join(cells)
    _write_lines(path, lines)


# -- symbolic links ----------------------------------------------------------------------------
def test_link_to_a_file_outside_the_condition_folder(lab: Lab) -> None:
    outside = lab.root / "elsewhere" / "r02.csv"
    outside.parent.mkdir()
    shutil.move(lab.bad / "r02.csv", outside)
    (lab.bad / "r02.csv").symlink_to(outside)
    p = lab.rejected()
    assert p.file == str(lab.bad / "r02.csv") and p.where is None
    assert "runs.csv row 2 (run 'r02')" in p.what
    assert f"resolves to {str(outside)!r}, outside the condition folder" in p.what
    assert "cp --dereference" in p.what and "loader.allow_external_links: true" in p.what
    # Both fixes the message names work: the setting ...
    lab.assert_bad_loads_as_before(LoaderSettings(u_range=(-10.0, 10.0),
                                                  allow_external_links=True))
    # ... or a copy in place of the link.
    (lab.bad / "r02.csv").unlink()
    shutil.copy(outside, lab.bad / "r02.csv")
    lab.assert_bad_loads_as_before()


def test_link_into_another_condition(lab: Lab) -> None:
    """A run file linked into another condition's folder would count one measurement twice."""
    (lab.bad / "r02.csv").unlink()
    (lab.bad / "r02.csv").symlink_to(Path("..", "c18N", "r02.csv"))
    p = lab.rejected()
    assert p.file == str(lab.bad / "r02.csv")
    assert str(lab.good.resolve() / "r02.csv") in p.what and "counts one measurement" in p.what


def test_linked_sub_folder_outside(lab: Lab) -> None:
    outside = lab.root / "logs_store"
    shutil.move(lab.bad / "logs", outside)
    (lab.bad / "logs").symlink_to(outside, target_is_directory=True)
    p = lab.rejected()
    assert p.file == str(lab.bad / "logs" / "r03.csv.gz") and "runs.csv row 3" in p.what
    assert "outside the condition folder" in p.what


def test_linked_condition_folder_is_accepted(lab: Lab) -> None:
    """data/raw/<condition> -> elsewhere/<condition> (how the tests link the shipped data)."""
    store = lab.root / "store" / "c20N"
    store.parent.mkdir()
    shutil.move(lab.bad, store)
    lab.bad.symlink_to(store, target_is_directory=True)
    lab.assert_bad_loads_as_before()
    # a link inside it that stays inside it is fine as well
    os.rename(store / "r02.csv", store / "r02_original.dat")
    (store / "r02.csv").symlink_to("r02_original.dat")
    lab.assert_bad_loads_as_before()


def test_broken_link(lab: Lab) -> None:
    (lab.bad / "r02.csv").unlink()
    (lab.bad / "r02.csv").symlink_to(lab.root / "gone.csv")
    p = lab.rejected()
    assert p.file == str(lab.bad / "r02.csv") and "runs.csv row 2" in p.what
    assert f"is a symbolic link to {str(lab.root / 'gone.csv')!r}, which does not exist" in p.what


def test_broken_link_to_a_condition_folder(lab: Lab) -> None:
    """A linked condition folder that was moved is listed and reported, not silently missing."""
    store = lab.root / "store" / "c20N"
    store.parent.mkdir()
    shutil.move(lab.bad, store)
    lab.bad.symlink_to(store, target_is_directory=True)
    shutil.move(store, lab.root / "moved")
    assert discover_conditions(lab.raw) == ["c18N", "c20N"]
    with pytest.raises(LogFormatError) as info:
        load_condition(lab.bad, SETTINGS)
    (p,) = info.value.problems
    assert p.file == str(lab.bad)
    assert p.what.startswith(f"is a symbolic link to {str(store)!r}, which does not exist")
    lab.assert_good_unchanged()


# -- the header of a log -----------------------------------------------------------------------
def test_two_columns_of_the_same_name(lab: Lab) -> None:
    """pandas would read the second theta_l as a channel 'theta_l.1'."""
    path = lab.bad / "r02.csv"
    lines = _lines(path)
    _write_lines(path, [line + "," + line.split(",")[3] for line in lines])
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), "header")
    assert "'theta_l' at columns 4, 5" in p.what and "rename or delete the extra" in p.what
    _write_lines(path, lines)  # the extra column deleted
    lab.assert_bad_loads_as_before()


def test_a_column_without_a_name_is_ignored(lab: Lab) -> None:
    """A trailing ',' on every line (spreadsheet exports) is accepted and invents no channel."""
    path = lab.bad / "r02.csv"
    _write_lines(path, [line + "," for line in _lines(path)])
    lab.assert_bad_loads_as_before()  # no channel 'Unnamed: 4'


def test_bom_and_crlf_log_is_accepted(lab: Lab) -> None:
    path = lab.bad / "r02.csv"
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes().replace(b"\n", b"\r\n"))
    lab.assert_bad_loads_as_before()


def test_tab_separated_log(lab: Lab) -> None:
    path = lab.bad / "r02.csv"
    path.write_text(path.read_text().replace(",", "\t"))
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), "header")
    assert "missing column(s) t, u, theta_u, theta_l" in p.what
    assert "seems to use tabs as separator; use ','" in p.what


def test_line_with_more_fields_than_the_header(lab: Lab) -> None:
    """A decimal comma: pandas' "Expected 4 fields in line 21" becomes the line to fix."""
    path = lab.bad / "r02.csv"
    lines = _lines(path)
    lines[20] = lines[20].replace(".", ",", 1)
    _write_lines(path, lines)
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), "line 21")
    assert "has 5 fields but the header has 4" in p.what and "decimal comma" in p.what


@pytest.mark.parametrize("bom", [b"", b"\xef\xbb\xbf"])
def test_non_utf8_byte_in_a_log(lab: Lab, bom: bytes) -> None:
    path = lab.bad / "r02.csv"
    lines = path.read_bytes().split(b"\n")
    lines[0] += b",temp_\xb0C"  # a Latin-1 degree sign in an extra column's name
    lines[1:] = [line + b",21" if line else line for line in lines[1:]]
    lines[7] += b"\xfe"  # and a second bad byte further down
    path.write_bytes(bom + b"\n".join(lines))
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), "line 1")
    assert "byte 0xB0 is not UTF-8 text" in p.what and "iconv -f latin1 -t utf-8" in p.what


# -- the files of a folder ---------------------------------------------------------------------
def test_listed_name_differs_in_case(lab: Lab) -> None:
    os.rename(lab.bad / "r02.csv", lab.bad / "R02.csv")
    with pytest.raises(LogFormatError) as info:
        load_condition(lab.bad, SETTINGS)
    listed, unlisted = info.value.problems  # the run, and the file nobody listed
    assert listed.file == str(lab.bad / "r02.csv")
    assert "does not exist ('R02.csv' does: the case differs)" in listed.what
    assert "not listed in runs.csv: R02.csv" in unlisted.what
    lab.assert_good_unchanged()


def test_folder_named_like_a_log(lab: Lab) -> None:
    (lab.bad / "r02.csv").unlink()
    (lab.bad / "r02.csv").mkdir()
    p = lab.rejected()
    assert p.file == str(lab.bad / "r02.csv") and "is a folder, not a file" in p.what
    # a folder named like a log that nobody lists is no data file: ignored
    (lab.bad / "r02.csv").rmdir()
    run = _run("r02", "r02.csv", 1.5, seed=1)
    write_run_csv(lab.bad / "r02.csv", run.t, run.u, run.theta_u, run.theta_l)
    (lab.bad / "extra.csv").mkdir()
    lab.assert_bad_loads_as_before()


def test_unlisted_log_in_upper_case(lab: Lab) -> None:
    """A stale OLD.CSV from a Windows logger is a data file too (it used to be ignored)."""
    shutil.copy(lab.bad / "r02.csv", lab.bad / "OLD.CSV")
    p = lab.rejected()
    assert p.file == str(lab.bad / "runs.csv")
    assert "not listed in runs.csv: OLD.CSV" in p.what and "move it out" in p.what


def test_control_characters_in_runs_csv(lab: Lab) -> None:
    path = lab.bad / "runs.csv"
    path.write_bytes(path.read_bytes().replace(b"r01,", b"r\x0001,", 1))
    with pytest.raises(LogFormatError) as info:
        load_condition(lab.bad, SETTINGS)
    first = info.value.problems[0]
    assert (first.file, first.where) == (str(path), "row 1")
    assert "control characters (e.g. NUL bytes) in 'run'" in first.what
    lab.assert_good_unchanged()


def test_runs_csv_field_beyond_the_csv_limit(lab: Lab) -> None:
    """Used to crash the loader (_csv.Error: field larger than field limit)."""
    path = lab.bad / "runs.csv"
    path.write_text(path.read_text().replace("r02,r02.csv", "r02" + "x" * 200_000 + ",r02.csv"))
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), "line 3")
    assert "field larger than field limit" in p.what and len(str(p)) < 500


# -- condition.yaml ----------------------------------------------------------------------------
@pytest.mark.parametrize(("old", "new", "key", "first", "line"), [
    ("lubricant: ondina oil 68\n", "lubricant: ondina oil 68\nnormal_force_N: 18.0\n",
     "normal_force_N", 2, 5),
    ("  k_m: 4.3228\n", "  k_m: 4.3228\n  k_m: 5.0\n", "k_m", 6, 7),
    ("known:\n  k_m: 4.3228\n", "known: {k_m: 4.3228, k_m: 5.0}\n", "k_m", 5, 5),
])
def test_key_given_twice_in_condition_yaml(lab: Lab, old, new, key, first, line) -> None:
    path = lab.bad / "condition.yaml"
    text = path.read_text()
    assert text.count(old) == 1
    path.write_text(text.replace(old, new))
    assert key in _lines(path)[first - 1] and key in _lines(path)[line - 1]
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), f"line {line}")
    assert f"key '{key}' is given twice (first at line {first})" in p.what
    assert "delete the one that is wrong" in p.what
    path.write_text(text)  # the second one deleted
    lab.assert_bad_loads_as_before()


@pytest.mark.parametrize(("value", "said"), [
    ("2006-13-45", "month must be in 1..12: '2006-13-45'"),  # read as a date
    ("1" * 5000, "Exceeds the limit (4300 digits)"),  # read as an integer
])
def test_yaml_value_that_cannot_be_constructed(lab: Lab, value: str, said: str) -> None:
    """Both used to crash the loader with a ValueError from inside PyYAML."""
    path = lab.bad / "condition.yaml"
    text = path.read_text()
    path.write_text(text + f"batch: {value}\n")
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), f"line {len(text.splitlines()) + 1}")
    assert said in p.what and "quote the value if it is text" in p.what and len(p.what) < 400
    path.write_text(text + f"batch: '{value}'\n")  # quoted, as the message says
    assert_same(snapshot(lab.bad), {**lab.before["c20N"]})


@pytest.mark.parametrize(("old", "new", "key", "said"), [
    ("id: c20N", "id:", "id", "is empty; expected the folder's name, id: c20N"),
    ("lubricant: ondina oil 68", "lubricant:", "lubricant", "got nothing (the value is empty)"),
    ("k_m: 4.3228", "k_m:", "known.k_m", "got nothing (the value is empty)"),
])
def test_empty_key_in_condition_yaml(lab: Lab, old, new, key, said) -> None:
    path = lab.bad / "condition.yaml"
    path.write_text(path.read_text().replace(old, new, 1))
    p = lab.rejected()
    assert (p.file, p.where) == (str(path), f"key '{key}'") and said in p.what


# -- numbers in messages -----------------------------------------------------------------------
_BIG = "1" + "0" * 400


def _fault_in_cell(column: str, value: str, row: int = 100):
    return lambda lab: _set_cell(lab.bad / "r02.csv", row, column, value)


def _fault_in_text(file: str, old: str, new: str):
    def apply(lab: Lab) -> None:
        path = lab.bad / file
        assert old in path.read_text()
        path.write_text(path.read_text().replace(old, new, 1))
    return apply


def _overflow_at_start(lab: Lab) -> None:
    """-1e308 then +1e308: the first difference overflows to inf (crashed round())."""
    _set_cell(lab.bad / "r02.csv", 1, "theta_u", "-1e308")
    _set_cell(lab.bad / "r02.csv", 2, "theta_u", "1e308")


@pytest.mark.parametrize(("fault", "file", "where", "shown"), [
    (_fault_in_cell("theta_u", "1e308"), "r02.csv", "row 100 (t=0.495 s)",
     "jumps by +1e+308 rad"),
    (_overflow_at_start, "r02.csv", "row 2 (t=0.005 s)", "jumps by +inf rad"),
    (_fault_in_cell("u", "1e308"), "r02.csv", "column 'u'", "(u = 1e+308 V)"),
    (_fault_in_cell("t", "1e308"), "r02.csv", "column 't'", "t=0.5 after 1e+308"),
    (_fault_in_text("runs.csv", ",1.5,", ",1e308,"), "runs.csv", "row 2", "u_c = 1e+308 V"),
    (_fault_in_text("condition.yaml", "normal_force_N: 20.5", f"normal_force_N: {_BIG}"),
     "condition.yaml", "key 'normal_force_N'", "got 1e+400"),
    (_fault_in_text("condition.yaml", "k_m: 4.3228", f"k_m: -{_BIG}"), "condition.yaml",
     "key 'known.k_m'", "got -1e+400"),
    (_fault_in_text("condition.yaml", "[25.0, 30.0]", f"[{_BIG}, 30.0]"), "condition.yaml",
     "key 'temperature_C'", "got [1e+400, 30]"),
])
def test_numbers_in_messages_have_six_digits(lab: Lab, fault, file, where, shown) -> None:
    """A corrupt value gives a number with 6 significant digits. (The cell 1e308 gave a
    309-digit "multiple of 2 pi", a first difference of inf crashed the loader, and so did the
    400-digit integers in condition.yaml.)"""
    fault(lab)
    p = lab.rejected()
    assert (p.file, p.where) == (str(lab.bad / file), where) and shown in p.what, str(p)
    assert not re.search(r"\d{8}", p.what), str(p)


@pytest.mark.parametrize(("fault", "file", "where", "length"), [
    (_fault_in_cell("theta_l", "9" * 400), "r02.csv", "column 'theta_l'", 400),
    (_fault_in_cell("theta_l", "x" * 100_000), "r02.csv", "column 'theta_l'", 100_000),
    (_fault_in_text("runs.csv", ",1.5,", f",{_BIG},"), "runs.csv", "row 2", len(_BIG)),
    (_fault_in_text("runs.csv", "steady_state,1.5", "y" * 10_000 + ",1.5"), "runs.csv",
     "row 2", 10_000),
])
def test_long_values_are_quoted_cut(lab: Lab, fault, file, where, length: int) -> None:
    """A value quoted from a file is cut after 60 characters, with its length."""
    fault(lab)
    p = lab.rejected()
    assert (p.file, p.where) == (str(lab.bad / file), where), str(p)
    assert f"... ({length} characters)" in p.what and len(p.what) < 300, str(p)


# -- sizes ---------------------------------------------------------------------------------------
def test_gzip_expanding_beyond_max_file_mb_is_not_read_whole(lab: Lab) -> None:
    """A 100 kB .gz of 10 GB: rejected after reading max_file_mb (if it were read whole this
    test would take minutes and 10 GB of memory)."""
    member = gzip.compress(b"0.005,1.5,0.01,0.02\n" * 50_000, mtime=0)  # 1 MB each
    path = lab.bad / "logs" / "r03.csv.gz"
    path.write_bytes(gzip.compress(b"t,u,theta_u,theta_l\n", mtime=0) + member * 10_000)
    assert path.stat().st_size < 30e6
    p = lab.rejected(LoaderSettings(u_range=(-10.0, 10.0), max_file_mb=1.0))
    assert p.file == str(path) and p.where is None
    assert p.what.startswith("decompresses to more than max_file_mb = 1 MB (it is ")
    assert "raise loader.max_file_mb in the config" in p.what


@pytest.mark.parametrize("file", ["logs/r03.csv.gz", "r02.csv"])
def test_log_larger_than_max_file_mb(lab: Lab, file: str) -> None:
    """The limit holds for plain and gzipped logs; raising the key, as the message says, loads
    the condition as before."""
    small = LoaderSettings(u_range=(-10.0, 10.0), max_file_mb=0.005)  # 5 kB; a log is ~10 kB
    with pytest.raises(LogFormatError) as info:
        load_condition(lab.bad, small)
    problems = {p.file: p for p in info.value.problems}
    p = problems[str(lab.bad / file)]
    assert "more than max_file_mb = 0.005 MB" in p.what
    assert "raise loader.max_file_mb in the config" in p.what
    lab.assert_bad_loads_as_before(LoaderSettings(u_range=(-10.0, 10.0), max_file_mb=0.05))


def test_default_max_file_mb_is_the_schema_default() -> None:
    schema = yaml.safe_load(SCHEMA.read_text())
    loader = schema["properties"]["loader"]["properties"]
    assert loader["max_file_mb"]["default"] == SETTINGS.max_file_mb == 200.0
    assert loader["allow_external_links"]["default"] is SETTINGS.allow_external_links is False


def test_nan_u_c(lab: Lab) -> None:
    _fault_in_text("runs.csv", ",1.5,", ",nan,")(lab)
    p = lab.rejected()
    assert (p.file, p.where) == (str(lab.bad / "runs.csv"), "row 2")
    assert "u_c is 'nan'; expected a finite voltage" in p.what


# =============================================================================================
# The summary history
# =============================================================================================
@pytest.fixture
def stage(tmp_path: Path):
    """Run a workflow script as Snakemake does (a ``snakemake`` object in its globals),
    restoring the process's logging afterwards (the script configures it for its log file)."""
    root = logging.getLogger()
    saved = (root.handlers[:], root.level)

    def run(script: str, **parts) -> str:
        log = tmp_path / f"{script}.log"
        runpy.run_path(str(SCRIPTS / f"{script}.py"), init_globals={
            "snakemake": SimpleNamespace(log=[str(log)], **{k: SimpleNamespace(**v)
                                                            for k, v in parts.items()})})
        for handler in root.handlers:
            handler.flush()
        return log.read_text()

    yield run
    for handler in root.handlers:
        if handler not in saved[0]:
            handler.close()
    root.handlers[:], root.level = saved


def _results(tmp_path: Path) -> dict[str, list]:
    from test_summary import three_conditions, write_documents

    return write_documents(tmp_path / "results", three_conditions())


def _edit_line(good: bytes, line: int, edit) -> bytes:
    lines = good.split(b"\n")
    lines[line - 1] = edit(lines[line - 1])
    return b"\n".join(lines)


_GARBAGE = bytes(range(256)) * 8
#: Damage done to a good history: (the damaged bytes, the line named, what is said).
_DAMAGE = {
    "non-numeric entry": (lambda good: _edit_line(good, 5, lambda x: b"x" + x), lambda good: 5,
                          "entry 'x1' is not a whole number >= 1"),
    "0 bytes": (lambda good: b"", None, "is empty (0 bytes)"),
    "binary garbage": (lambda good: _GARBAGE, lambda good: _GARBAGE[:0x80].count(b"\n") + 1,
                       "byte 0x80 is not UTF-8 text"),
    "cut off": (lambda good: good[:-3], lambda good: good.count(b"\n"),
                "the last line is incomplete (no line end): the file was cut off"),
    "a short line": (lambda good: _edit_line(good, 7, lambda x: x.rsplit(b",", 1)[0]),
                     lambda good: 7, "has 5 fields, expected 6"),
    "another header": (lambda good: good.replace(b"entry", b"run", 1), lambda good: 1,
                       "not a summary history: expected the columns"),
}


@pytest.mark.parametrize("damage", list(_DAMAGE))
def test_damaged_history(tmp_path: Path, stage, damage: str) -> None:
    from stickslip.report import tracking as tr

    files = _results(tmp_path)
    inputs = {"records": files["records"], "params": files["params"],
              "thresholds": files["thresholds"], "points": files["points"],
              "experiments": files["experiments"]}
    summary_csv, history = tmp_path / "summary.csv", tmp_path / "summary_history.csv"
    stage("build_summary", input=inputs, output={"summary": summary_csv},
          params={"history": history})
    good = history.read_bytes()
    expected = tr.summary_frame(tr.collect_results(*inputs.values()))
    assert good.count(b"\n") == 1 + expected.size  # header, one entry: every cell of the summary
    make, line, what = _DAMAGE[damage]
    where = None if line is None else f"line {line(good)}"
    history.write_bytes(make(good))
    damaged = history.read_bytes()
    summary_csv.unlink()

    log = stage("build_summary", input=inputs, output={"summary": summary_csv},
                params={"history": history})
    located = f"{history}: {where}: " if where else f"{history}: "
    assert located + what in log, log
    assert "appended nothing to the history" in log and "move it away" in log
    assert history.read_bytes() == damaged  # untouched
    assert tr.read_summary(summary_csv).equals(expected)  # the summary is still written

    section_json = tmp_path / "summary.json"
    log = stage("build_summary_section", input={"summary": str(summary_csv)},
                output={"section": section_json}, params={"history": str(history)})
    assert located + what in log
    section = json.loads(section_json.read_text())
    text = json.dumps(section)
    assert "cannot be read, so this run appended nothing to it" in text
    assert str(escape(located + what)) in text and "move it away" in text
    assert "Conditions" in text  # the table is still there
    assert history.read_bytes() == damaged


def test_history_moved_away_starts_anew(tmp_path: Path, stage) -> None:
    """Doing what the message says: the damaged file moved away, the next run starts a new
    history and the moved file is as it was."""
    files = _results(tmp_path)
    inputs = {k: files[k] for k in ("records", "params", "thresholds", "points", "experiments")}
    history = tmp_path / "summary_history.csv"
    history.write_bytes(b"")
    moved = history.rename(tmp_path / "summary_history.damaged.csv")
    log = stage("build_summary", input=inputs, output={"summary": tmp_path / "summary.csv"},
                params={"history": history})
    assert f"history entry 1 appended to {history}" in log
    assert moved.read_bytes() == b""


# =============================================================================================
# The configuration
# =============================================================================================
def _config(**changes) -> dict:
    """The shipped config validated by the schema (defaults filled in, as Snakemake does), with
    ``changes`` applied: ``{"continuation.u_min": 7.0}``."""
    from snakemake.utils import validate

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    for path, value in changes.items():
        *parents, last = path.split(".")
        node = config
        for key in parents:
            node = node.setdefault(key, {})
        node[last] = value
    validate(config, str(SCHEMA))  # the schema lets each of these through
    return config


def test_shipped_config_passes() -> None:
    assert config_problems(_config()) == []


@pytest.mark.parametrize(("changes", "message"), [
    ({"continuation.u_min": 7.0},
     "continuation.u_min (7 V) must be below continuation.u_max (6 V)"),
    ({"continuation.u_step": 8.0},
     "continuation.u_step (8 V) is larger than the range continuation.u_max - "
     "continuation.u_min (6 V): the diagram would have one voltage; lower u_step"),
    ({"continuation.ds_min": 0.1},
     "continuation.ds_min (0.1) is larger than continuation.ds_max (0.05): every branch would "
     "be given up at its first step; lower ds_min"),
    ({"continuation.seeds": [1.0, 7.5]},
     "continuation.seeds[1] = 7.5 V is outside [continuation.u_min, continuation.u_max] = "
     "[0, 6] V; the continuation would skip it without a word: move it inside or remove it"),
    ({"continuation.amplitude_voltages": [1.0, 3.0, 6.5]},
     "continuation.amplitude_voltages[2] = 6.5 V is outside [continuation.u_min, "
     "continuation.u_max] = [0, 6] V; no orbit is computed there"),
    ({"continuation.u_min": float("nan")},
     "continuation.u_min (nan V) must be below continuation.u_max (6 V)"),
    ({"experiment.timeseries_u_c": [2.0, 12.0]},
     "experiment.timeseries_u_c[1] = 12 V is outside the amplifier's range [amplifier.u_min, "
     "amplifier.u_max] = [-10, 10] V; choose measured voltages"),
    ({"loader.gap_factor": float("nan")}, "loader setting 'gap_factor' must be a number > 1, "
     "got nan"),
    ({"loader.max_file_mb": float("inf")}, "loader setting 'max_file_mb' must be a number > 0, "
     "got inf"),
])
def test_config_rule_across_keys(changes: dict, message: str) -> None:
    """Each passes the schema; check_config refuses it naming the key, and only that."""
    problems = config_problems(_config(**changes))
    assert len(problems) == 1 and message in problems[0], problems
    with pytest.raises(ValueError, match=re.escape(f"config: {problems[0]}")):
        check_config(_config(**changes))


def test_config_seeds_checked_against_a_sound_range_only() -> None:
    """u_min > u_max is one mistake: one message, not one per seed as well."""
    problems = config_problems(_config(**{"continuation.u_min": 7.0,
                                          "continuation.seeds": [1.0, 2.0]}))
    assert problems == ["continuation.u_min (7 V) must be below continuation.u_max (6 V): they "
                        "are the voltage range of the bifurcation diagrams"]


def test_every_config_problem_at_once() -> None:
    with pytest.raises(ValueError) as info:
        check_config(_config(**{"amplifier.u_min": 10.0, "continuation.seeds": [9.0]}))
    lines = str(info.value).splitlines()
    assert lines == [
        "config: amplifier.u_min (10 V) must be below amplifier.u_max (10 V): they are the "
        "amplifier's input range",
        "config: continuation.seeds[0] = 9 V is outside [continuation.u_min, "
        "continuation.u_max] = [0, 6] V; the continuation would skip it without a word: move "
        "it inside or remove it (seeds: [] for none)"]


@pytest.mark.parametrize(("key", "value", "said"), [
    ("max_file_mb", 0, "less than or equal to the minimum of 0"),
    ("allow_external_links", "yes", "'yes' is not of type 'boolean'"),
    ("max_file_gb", 1, "'max_file_gb' was unexpected"),
])
def test_schema_checks_the_loader_keys(key: str, value, said: str) -> None:
    from snakemake.exceptions import WorkflowError

    with pytest.raises(WorkflowError) as info:
        _config(**{f"loader.{key}": value})
    assert said in str(info.value) or said in str(info.value.args)



# =============================================================================================
# Isolation: one condition's failure is its own (stickslip.workflow.run_condition_job and the
# readers of its placeholders)
# =============================================================================================
_PNG = b"\x89PNG\r\n\x1a\n"


def _outputs(tmp_path, name="c1"):
    folder = tmp_path / "results" / "conditions" / name
    return [folder / "points.json", folder / "continuation.csv", folder / "figures" / "b.png"]


def test_a_failing_condition_job_leaves_placeholders_that_say_why(tmp_path):
    outputs = _outputs(tmp_path)

    def work():
        raise ZeroDivisionError("the return map has no fixed point")

    record = run_condition_job(work, stage="continuation", outputs=outputs,
                               log_file="logs/conditions/c1/continue.log", condition="c1")
    assert record["status"] == FAILED
    doc = json.loads(outputs[0].read_text())
    assert doc == record
    assert doc["message"] == "ZeroDivisionError: the return map has no fixed point"
    assert doc["log"] == "logs/conditions/c1/continue.log" and doc["stage"] == "continuation"
    table = pd.read_csv(outputs[1])
    assert table.loc[0, "status"] == FAILED and "fixed point" in table.loc[0, "message"]
    assert outputs[2].read_bytes().startswith(_PNG)
    assert failure_of(outputs[0]) == record


def test_a_job_after_a_failure_does_not_run_and_says_which_stage_failed(tmp_path):
    upstream = tmp_path / "params.json"
    upstream.write_text(json.dumps(status_document(
        FAILED, "identification", "no motion: the lower disc never moves", "logs/id.log")))
    ran = []
    outputs = _outputs(tmp_path)
    record = run_condition_job(lambda: ran.append(1), stage="continuation", outputs=outputs,
                               log_file="x.log", condition="c1", upstream=[upstream])
    assert not ran
    assert record["status"] == SKIPPED
    assert "identification stage failed" in record["message"]
    assert "no motion" in record["message"] and record["log"] == "logs/id.log"


def test_a_job_that_succeeds_writes_its_own_outputs(tmp_path):
    out = _outputs(tmp_path)[0]
    out.parent.mkdir(parents=True)
    assert run_condition_job(lambda: out.write_text('{"A": 1}'), stage="s", outputs=[out],
                             log_file=None, condition="c1") is None
    assert json.loads(out.read_text()) == {"A": 1} and failure_of(out) is None


def test_failures_are_split_off_and_shown_in_their_section(tmp_path):
    good, bad = tmp_path / "good" / "discrepancy.json", tmp_path / "bad" / "discrepancy.json"
    for path, doc in ((good, {"verdict": ["none"]}),
                      (bad, status_document(SKIPPED, "discrepancy", "not run: x", "l.log"))):
        path.parent.mkdir()
        path.write_text(json.dumps(doc))
    ok, failed = split_failed([good, bad])
    assert ok == [str(good)] and set(failed) == {"bad"}
    section = with_failures(Section("What the model gets wrong", anchor="discrepancy"), failed,
                            "discrepancy")
    text = json.dumps(section.to_dict())
    assert "Condition: bad" in text and "not run: x" in text and "l.log" in text


def test_the_summary_row_of_a_condition_that_could_not_be_identified():
    failed = {"name": "c1", "status": "failed", "stage": "identification",
              "message": "c1 cannot be identified: no motion"}
    skipped = status_document(SKIPPED, "continuation", "not run", "l.log")
    record = {"valid": True, "checksum": "ab", "info": {"normal_force_N": 20.5,
                                                        "temperature_C": [25, 30]}}
    row = summary_row("c1", ConditionResults(record, failed, failed, skipped,
                                             {"no_vibration_above": {"value": 3.8}}, skipped))
    assert row["failures"] == "identification: failed;continuation: skipped"
    assert row["E_experiment_V"] == "3.8" and row["verdict"] == "" and row["u_E_V"] == ""
    assert not any(key.endswith("_ci95_low") for key in row)


@pytest.mark.parametrize("doc", [{"status": "identified", "parameters": {}},
                                 {"verdict": ["none"]}, {"status": "undetermined"}])
def test_a_result_is_not_a_failure(doc):
    assert failure_of(doc) is None


# =============================================================================================
# Workflow: a good condition beside bad ones, then no valid condition at all
# =============================================================================================
@pytest.fixture(scope="module")
def fault_run(tmp_path_factory):
    """One small workflow run (tests/conftest.py's helpers) on a short virtual-set-up condition
    ``good``, beside ``noise`` (its runs with angles of +-3 counts of noise: passes the loader,
    cannot be identified), an invalid folder named ``model`` (the name of a results
    folder) and ``broken``, a copy of ``good`` whose manifest lists a log that is not there
    (with a stale result from an earlier run); cheap settings (no output-error stage, no
    simulations)."""
    from conftest import e2e_config, make_workdir, snakemake

    from stickslip import rig
    from stickslip.model import NOMINAL

    config = e2e_config()
    config["parameter_sets"] = {"nominal": "nominal"}
    config["identification"] = {**config.get("identification", {}), "output_error": False,
                                "bootstrap": 20}
    workdir = make_workdir(tmp_path_factory.mktemp("faults") / "run", config, conditions=())
    raw = workdir / "data" / "raw"
    info = ConditionInfo(id="good", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                         lubricant="ondina oil 68", known={"k_m": NOMINAL.k_m})
    protocol = rig.Protocol(staircase_levels=(0.5, 1.0, 2.0, 3.0), staircase_dwell_s=8.0,
                            constant_u=(1.5,), constant_duration_s=20.0,
                            steady_u_c=(1.0, 4.5), steady_duration_s=25.0, spin_up_s=4.0)
    runs = [r.run for r in rig.record_condition(rig.ConditionSpec(info, NOMINAL), rig.Sensing(),
                                                protocol, 3)]
    write_condition(raw / "good", info, runs, float_format="%.6f")
    q, rng = 2 * np.pi / 2000, np.random.default_rng(0)
    noisy = [dataclasses.replace(r, theta_u=q * rng.integers(-3, 4, r.t.size),
                                 theta_l=q * rng.integers(-3, 4, r.t.size)) for r in runs]
    write_condition(raw / "noise", dataclasses.replace(info, id="noise"), noisy,
                    float_format="%.6f")
    (raw / "model").mkdir()
    (raw / "model" / "condition.yaml").write_text("id: model\n")
    shutil.copytree(raw / "good", raw / "broken")
    (raw / "broken" / "condition.yaml").write_text(
        (raw / "good" / "condition.yaml").read_text().replace("id: good", "id: broken"))
    missing = next(raw.glob("broken/ss_*"))
    missing.unlink()
    stale = workdir / "results" / "conditions" / "broken" / "params.json"
    stale.parent.mkdir(parents=True)
    stale.write_text("{}")
    load_condition(raw / "noise", SETTINGS)  # the loader accepts it
    first = snakemake("--cores", "2", cwd=workdir, timeout=900)
    summary = workdir / "results" / "summary.csv"
    first_summary = (pd.read_csv(summary, dtype=str, keep_default_na=False)
                     if summary.exists() else None)
    empty = workdir / "only_invalid"
    empty.mkdir()
    shutil.copytree(raw / "model", empty / "model")
    report = workdir / "reports" / "report.html"
    before = report.read_text() if report.exists() else ""
    second = snakemake("--cores", "2", "--config", f"raw={empty}", cwd=workdir, timeout=900)
    return SimpleNamespace(workdir=workdir, first=first, second=second, first_report=before,
                           first_summary=first_summary, missing=missing.name, good_runs=runs,
                           report=report.read_text() if report.exists() else "")


def test_an_invalid_condition_is_reported_and_its_stale_results_deleted(fault_run) -> None:
    w = fault_run.workdir
    assert fault_run.first.returncode == 0, fault_run.first.stdout
    record = json.loads((w / "results/conditions/broken/ingest.json").read_text())
    assert not record["valid"]
    assert any(fault_run.missing in p and "does not exist" in p for p in record["problems"])
    assert not (w / "results/conditions/broken/params.json").exists()
    assert "REJECTED" in fault_run.first_report and fault_run.missing in fault_run.first_report
    good = json.loads((w / "results/conditions/good/ingest.json").read_text())
    assert good["valid"] and len(good["runs"]) == len(fault_run.good_runs)


def test_a_condition_that_cannot_be_identified_beside_a_good_one(fault_run) -> None:
    run, w = fault_run, fault_run.workdir
    assert run.first.returncode == 0, run.first.stdout
    html = run.first_report
    failed = json.loads((w / "results/conditions/noise/params.json").read_text())
    assert failed["status"] == "failed" and "no motion" in failed["message"]
    assert failed["log"] == "logs/identification/identify_models.log"
    skipped = json.loads((w / "results/conditions/noise/discrepancy.json").read_text())
    assert skipped["status"] == "skipped" and "identification stage failed" in skipped["message"]
    # The report renders every section; the noise condition's say what failed and why.
    assert "Condition: noise" in html and str(escape("no motion")) in html
    assert "logs/identification/identify_models.log" in html
    good = json.loads((w / "results/conditions/good/params.json").read_text())
    assert good["status"] == "identified" and good["parameters"]["T_sl"]["value"] > 0
    assert "verdict" in json.loads((w / "results/conditions/good/discrepancy.json").read_text())
    rows = run.first_summary.set_index("condition")
    assert rows.loc["noise", "failures"].startswith("identification: failed")
    assert rows.loc["good", "failures"] == "" and rows.loc["good", "T_sl"] != ""


def test_a_condition_named_like_a_results_folder_deletes_nothing(fault_run) -> None:
    w = fault_run.workdir
    assert fault_run.first.returncode == 0
    record = json.loads((w / "results/conditions/model/ingest.json").read_text())
    assert not record["valid"] and "runs.csv" in " ".join(record["problems"])
    for name in ("thresholds.json", "points.json", "continuation.csv", "bifurcation.png"):
        assert (w / "results/model/nominal" / name).stat().st_size > 0, name


def test_no_valid_condition_ends_with_a_message_and_a_report_that_says_so(fault_run) -> None:
    second = fault_run.second
    assert second.returncode == 0, second.stdout
    assert "No valid condition in" in second.stdout
    html = fault_run.report
    assert html != fault_run.first_report  # not the stale report of the first run
    assert "Condition: good" not in html and "REJECTED" in html
    assert "No valid condition" in html
