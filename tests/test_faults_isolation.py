"""Fault catalogue, isolation: one condition's failure is its own (to be merged into
tests/test_faults.py)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from stickslip.report import Section, with_failures
from stickslip.tracking import ConditionResults, summary_row
from stickslip.workflow import (
    FAILED,
    SKIPPED,
    failure_of,
    run_condition_job,
    split_failed,
    status_document,
)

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
