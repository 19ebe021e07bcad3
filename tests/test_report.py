"""Unit tests of the report helpers (stickslip.report) and of the friction figure (plotting)."""

from __future__ import annotations

import base64
import html as htmllib
import json
import math
import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import stickslip
from stickslip import report
from stickslip.model import NOMINAL
from stickslip.report import (
    NA,
    Report,
    Section,
    dangling_links,
    details,
    figure_html,
    format_cell,
    html_table,
    paragraph,
    render_html,
    run_dependent,
    save_png,
    short_commit,
    strip_png_metadata,
    without_run_dependent,
    write_report,
)
from stickslip.report import model as report_model
from stickslip.report.friction import plot_friction_laws
from stickslip.report.model import (
    comparison_table,
    format_intervals,
    intervals_table,
    is_interval_list,
    model_section,
    properties_table,
    thresholds_table,
)
from stickslip.report.style import save_figure

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DATA_URI = re.compile(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"')


def sample_thresholds(name: str = "nominal") -> dict:
    """A thresholds dict of the shape of ``Thresholds.to_dict()`` (values made up), plus the
    documented parameters that the ``compute_thresholds`` rule adds."""
    return {
        "parameter_set": name,
        "parameters": NOMINAL.to_dict(),
        "friction_type": {"value": "7c", "description": "humped (Fig. 7c)"},
        "u_E": {"value": 0.15085, "unit": "V", "description": "eq. (7)"},
        "d_min": {"value": -0.0012447, "unit": "N m s/rad", "description": "eq. (10)"},
        "u_h1": {"value": 0.18488, "unit": "V", "description": "Hopf point, eq. (16)"},
        "u_g1": {
            "value": None,
            "unit": "V",
            "description": "eq. (17)",
            "absent_reason": "T_cl has no local maximum <here>",
        },
        "uniqueness": {
            "holds": True,
            "margin": {"value": 2.2855, "unit": "N m s/rad", "description": "margin"},
        },
        "intervals": {
            "las_isolated": {
                "value": [[0.15085, 0.18488], [1.6851, "inf"]],
                "unit": "V",
                "description": "local asymptotic stability, eq. (10)",
            },
            "gas_equilibrium_set": {"value": [], "unit": "V", "description": "types 6, 7a"},
        },
        "omega_scan": {"value": [1.4e-12, 36.8], "unit": "rad/s", "description": "scan"},
        "notes": [],
        "conventions": {"infinity": 'unbounded interval ends are the string "inf"'},
        report_model.DOCUMENTED_PARAMETERS_KEY: NOMINAL.to_documented_dict(),
    }


@pytest.fixture
def png_file(tmp_path):
    fig = Figure(figsize=(1, 1))
    fig.add_subplot().plot([0, 1], [0, 1])
    return save_figure(fig, tmp_path / "f.png")


# -- cells, intervals ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, NA),
        (math.nan, NA),
        (math.inf, "∞"),
        (-math.inf, "−∞"),
        (True, "yes"),
        (False, "no"),
        (3, "3"),
        (np.float64(2.0), "2"),
        (np.bool_(True), "yes"),
        (pd.NA, NA),
        (0.123456789, "0.12346"),
        ("V", "V"),
    ],
)
def test_format_cell(value, text):
    assert format_cell(value) == text


def test_format_intervals():
    text = format_intervals([[0.15, 0.18], [1.68, None]])
    assert text == "[0.15, 0.18] ∪ [1.68, ∞) V"
    assert format_intervals([[0.9, "inf"]], unit="") == "[0.9, ∞)"
    assert format_intervals([[None, 2.0]]) == "(−∞, 2] V"
    assert format_intervals([]) == "none"


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ([[0.1, 0.2], [0.3, None]], True),
        ([[0.1, "inf"]], True),
        ([], True),
        ([0.1, 0.2], False),
        ("[0.1, 0.2]", False),
        ([["a", "b"]], False),
        ([[1, 2, 3]], False),
        ({"low": 1}, False),
    ],
)
def test_is_interval_list(value, expected):
    assert is_interval_list(value) is expected


# -- blocks ------------------------------------------------------------------------------------
def test_html_table_escapes_and_formats():
    df = pd.DataFrame({"name": ["<script>x</script>", "b"], "value": [1.0 / 3.0, None]})
    html = html_table(df, caption="A & B")
    assert "<script>" not in html
    assert "&lt;script&gt;" in html
    assert "<figcaption>A &amp; B</figcaption>" in html
    assert "0.33333" in html
    assert f'<td class="nowrap">{NA}</td>' in html  # "value" columns do not wrap
    assert "<th>name</th><th>value</th>" in html
    assert '<table class="data">' in html


def test_html_table_rejects_non_frames():
    with pytest.raises(TypeError, match="DataFrame"):
        html_table([{"a": 1}])  # type: ignore[arg-type]


def test_paragraph_and_details_escape():
    assert paragraph("a < b") == "<p>a &lt; b</p>"
    html = details("more <x>", "<p>body</p>", open=True)
    assert html.startswith("<details open><summary>more &lt;x&gt;</summary>")
    assert "<p>body</p>" in html


def test_figure_html_from_figure_bytes_and_file(png_file):
    fig = Figure(figsize=(2, 1))
    fig.add_subplot().plot([0, 1], [1, 0])
    for source in (fig, png_file, str(png_file), png_file.read_bytes()):
        html = figure_html(source, caption="cap <1>", alt="alt")
        (payload,) = DATA_URI.findall(html)
        assert base64.b64decode(payload).startswith(PNG_SIGNATURE)
        assert "<figcaption>cap &lt;1&gt;</figcaption>" in html
        assert 'alt="alt"' in html


def test_figure_html_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.png"):
        figure_html(tmp_path / "missing.png")
    (tmp_path / "fake.png").write_text("not a png")
    with pytest.raises(ValueError, match="not PNG data"):
        figure_html(tmp_path / "fake.png")
    with pytest.raises(TypeError, match="Figure, PNG bytes or a PNG file"):
        figure_html(42)  # type: ignore[arg-type]


# -- sections ----------------------------------------------------------------------------------
def test_section_json_round_trip(tmp_path):
    inner = Section("Inner", blocks=[paragraph("x")])
    section = Section("Outer", blocks=(paragraph("y"),), subsections=[inner], anchor="outer")
    assert isinstance(section.blocks, tuple) and isinstance(section.subsections, tuple)
    path = section.to_json(tmp_path / "sections" / "s.json")
    assert Section.load(path) == section


def test_section_validation(tmp_path):
    with pytest.raises(ValueError, match="non-empty title"):
        Section("  ")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"title": "t", "figures": []}))
    with pytest.raises(ValueError, match=r"bad\.json: not a report section"):
        Section.load(bad)


# -- thresholds --------------------------------------------------------------------------------
def test_thresholds_table_keeps_order_units_and_absent_reasons():
    table = thresholds_table(sample_thresholds())
    assert list(table["quantity"]) == ["u_E", "d_min", "u_h1", "u_g1", "uniqueness.margin"]
    assert list(table["unit"]) == ["V", "N m s/rad", "V", "V", "N m s/rad"]
    absent = table.set_index("quantity").loc["u_g1"]
    assert absent["value"] is None or np.isnan(absent["value"])
    assert absent["note"] == "T_cl has no local maximum <here>"


def test_thresholds_table_tolerates_new_keys():
    data = sample_thresholds()
    data["omega_new"] = {"value": "inf", "unit": "rad/s", "description": "added later"}
    data["group"] = {"deeper": {"q": {"value": 1, "unit": "V"}}}
    data["some_flag"] = "whatever"
    table = thresholds_table(data)
    assert list(table["quantity"])[-2:] == ["omega_new", "group.deeper.q"]
    assert table["value"].iloc[-2] == math.inf
    props = properties_table(data).set_index("property")["value"]
    assert props["some_flag"] == "whatever"


def test_intervals_table():
    table = intervals_table(sample_thresholds()).set_index("interval")
    assert list(table.index) == ["intervals.las_isolated", "intervals.gas_equilibrium_set"]
    assert table.loc["intervals.las_isolated", "range"] == "[0.1509, 0.1849] ∪ [1.685, ∞) V"
    assert table.loc["intervals.gas_equilibrium_set", "range"] == "none"
    bare = intervals_table({"stable": [[0.1, None]]}).set_index("interval")
    assert bare.loc["stable", "range"] == "[0.1, ∞) V"


def test_properties_table():
    props = properties_table(sample_thresholds()).set_index("property")
    assert list(props.index) == ["friction_type", "uniqueness.holds", "omega_scan", "notes"]
    assert props.loc["friction_type", "value"] == "7c"
    assert props.loc["friction_type", "description"] == "humped (Fig. 7c)"
    assert props.loc["uniqueness.holds", "value"] == "yes"
    assert props.loc["omega_scan", "value"] == "1.4e-12, 36.8 rad/s"
    assert props.loc["notes", "value"] == "none"


def test_parameters_table_documented_or_plain():
    documented = report_model.parameters_table(NOMINAL.to_documented_dict())
    plain = report_model.parameters_table(NOMINAL.to_dict())
    pd.testing.assert_frame_equal(documented, plain)
    row = documented.set_index("parameter").loc["J_u"]
    assert row["value"] == NOMINAL.J_u and row["unit"] == "kg m^2/rad"


def test_comparison_table_unions_quantities():
    a = sample_thresholds("a")
    b = sample_thresholds("b")
    b["extra"] = {"value": 1.0, "unit": "V", "description": ""}
    del b["u_h1"]
    df = comparison_table({"a": a, "b": b})
    assert list(df.columns) == ["quantity", "unit", "a", "b"]
    assert list(df["quantity"]) == [
        "friction_type",
        "uniqueness.holds",
        *["u_E", "d_min", "u_h1", "u_g1", "uniqueness.margin", "extra"],
    ]
    row = df.set_index("quantity")
    assert row.loc["friction_type", "a"] == "7c" and row.loc["uniqueness.holds", "b"] is True
    assert row.loc["u_h1", "b"] is None
    assert row.loc["extra", "b"] == 1.0


def test_model_section(png_file):
    data = {"nominal": sample_thresholds("nominal"), "weak": sample_thresholds("weak")}
    section = model_section(data, {"nominal": png_file, "weak": png_file})
    assert section.title == "Model and thresholds"
    assert [s.title for s in section.subsections] == [
        "Parameter set: nominal",
        "Parameter set: weak",
    ]
    html = "\n".join(section.blocks)
    assert "Thresholds by parameter set" in html  # comparison of the sets
    sub = "\n".join(section.subsections[0].blocks)
    assert len(DATA_URI.findall(sub)) == 1
    for text in (
        "0.15085",
        "T_cl has no local maximum &lt;here&gt;",
        "humped (Fig. 7c)",
        "[0.1509, 0.1849] ∪ [1.685, ∞) V",
        "k_theta",
        "kg m^2/rad",
    ):
        assert text in sub


def test_model_section_needs_every_figure(png_file):
    with pytest.raises(ValueError, match=r"no friction figure for parameter set\(s\) \['weak'\]"):
        model_section(
            {"nominal": sample_thresholds(), "weak": sample_thresholds()}, {"nominal": png_file}
        )


def test_model_section_from_the_real_thresholds(png_file):
    thresholds = pytest.importorskip("stickslip.thresholds")
    data = json.loads(json.dumps(thresholds.compute_thresholds(NOMINAL).to_dict()))
    section = model_section({"nominal": data}, {"nominal": png_file})
    text = htmllib.unescape("\n".join(section.subsections[0].blocks))
    quantities = [key for key, entry in data.items() if report_model.is_quantity(entry)]
    assert {"u_E", "u_h1", "d_min"} <= set(quantities)
    for key in quantities:
        value = data[key]["value"]
        assert f"<td>{key}</td>" in text
        assert (
            format_cell(float(value)) if value is not None else data[key]["absent_reason"]
        ) in text
    assert f'<td class="nowrap">{data["friction_type"]["value"]}</td>' in text
    for key in data["intervals"]:
        assert f"<td>intervals.{key}</td>" in text


# -- whole report ------------------------------------------------------------------------------
def test_render_html_is_self_contained_and_escaped(png_file):
    sections = (
        Section("Results", blocks=(figure_html(png_file),)),
        Section("Results", blocks=(paragraph("second"),)),
    )
    config = {"parameter_sets": {"nominal": "nominal"}, "report": {"title": "<T>"}}
    html = render_html(Report(title="Title <&>", sections=sections, config=config))
    assert html.startswith("<!DOCTYPE html>")
    assert "<title>Title &lt;&amp;&gt;</title>" in html
    assert f"stickslip {stickslip.__version__}" in html
    assert "<code>parameter_sets.nominal</code>" in html and "&lt;T&gt;" in html
    # unique anchors for equal titles, and the table of contents links them
    assert 'id="results"' in html and 'id="results-2"' in html
    assert 'href="#results-2"' in html
    # no external resources: every src/href is an anchor or a data URI
    assert not re.search(r'(?:src|href)="(?!#|data:)', html)
    assert len(DATA_URI.findall(html)) == 1


def test_write_report_from_section_files(tmp_path, png_file):
    files = [
        Section("One", blocks=(paragraph("first"),)).to_json(tmp_path / "one.json"),
        Section("Two", blocks=(figure_html(png_file),)).to_json(tmp_path / "two.json"),
    ]
    out = write_report(tmp_path / "out" / "report.html", "T", files, config={"a": 1})
    html = out.read_text(encoding="utf-8")
    assert html.index(">One</h2>") < html.index(">Two</h2>")
    assert "<code>a</code></td><td>1</td>" in html


def test_render_html_is_deterministic_and_shows_the_commit(png_file):
    sections = (Section("One", blocks=(figure_html(png_file), paragraph("x"))),)
    first = render_html(Report("T", sections, commit="0123456789abcdef" * 2 + "01234567-dirty"))
    again = render_html(Report("T", sections, commit="0123456789abcdef" * 2 + "01234567-dirty"))
    assert first == again  # no generation time
    assert "commit <code>0123456789ab-dirty</code>" in first
    assert "generated" not in first
    assert "@media print" in first and "beforeprint" in first  # printable, folds opened
    assert short_commit("unknown") == "unknown" and short_commit("abc") == "abc"


def test_internal_links_must_resolve():
    table = html_table(pd.DataFrame({"condition": ["a<b", "c"], "x": [1.0, 2.0]}),
                       links={"condition": {"a<b": "data-a-b"}})
    assert '<td><a href="#data-a-b">a&lt;b</a></td>' in table
    assert "<td>c</td>" in table
    target = Section("Target", anchor="data-a-b")
    render_html(Report("T", (Section("S", blocks=(table,)), target)))
    with pytest.raises(ValueError, match=r"no section has: \['data-a-b'\]"):
        render_html(Report("T", (Section("S", blocks=(table,)),)))
    assert dangling_links('<a href="#x"></a><p id="y"></p><a href="#y"></a>') == ["x"]


def test_run_dependent_blocks_are_removed_for_comparison():
    blocks = (paragraph("stable"), run_dependent(paragraph("took 1.23 s")))
    other = (paragraph("stable"), run_dependent(paragraph("took 4.56 s")))
    a = render_html(Report("T", (Section("S", blocks=blocks),)))
    b = render_html(Report("T", (Section("S", blocks=other),)))
    assert a != b
    assert without_run_dependent(a) == without_run_dependent(b)
    assert "took" not in without_run_dependent(a) and "stable" in without_run_dependent(a)


def png_chunks(data: bytes) -> list[bytes]:
    kinds, pos = [], 8
    while pos < len(data):
        length = int.from_bytes(data[pos:pos + 4], "big")
        kinds.append(data[pos + 4:pos + 8])
        pos += 12 + length
    return kinds


def test_embedded_pngs_have_no_metadata_and_are_reproducible(tmp_path):
    fig = Figure(figsize=(2, 1))
    fig.add_subplot().plot([0, 1], [1, 0])
    fig.savefig(tmp_path / "with_text.png", metadata={"Software": "x", "Comment": "made now"})
    raw = (tmp_path / "with_text.png").read_bytes()
    assert b"tEXt" in png_chunks(raw)
    stripped = report.png_bytes(tmp_path / "with_text.png")
    assert b"tEXt" not in png_chunks(stripped) and b"IDAT" in png_chunks(stripped)
    assert png_chunks(stripped)[-1] == b"IEND" and stripped.startswith(PNG_SIGNATURE)
    # the same figure gives the same bytes, however it is saved
    assert report.png_bytes(fig) == report.png_bytes(fig)
    assert save_png(fig, tmp_path / "a.png").read_bytes() == report.png_bytes(fig)
    assert report.png_bytes(tmp_path / "with_text.png") == strip_png_metadata(stripped)
    with pytest.raises(ValueError, match="truncated PNG"):
        strip_png_metadata(raw[:-5])


# -- friction figure ---------------------------------------------------------------------------
def test_plot_friction_laws():
    fig = plot_friction_laws(NOMINAL, omega_max=3.0, n=51)
    assert isinstance(fig, Figure)
    upper_ax, lower_ax = fig.axes
    for ax, law in ((upper_ax, NOMINAL.upper_friction), (lower_ax, NOMINAL.lower_friction)):
        assert ax.get_xlabel().endswith("[rad/s]") and "angular velocity" in ax.get_xlabel()
        assert ax.get_ylabel().endswith("[N m]") and "friction torque" in ax.get_ylabel()
        assert ax.get_xlim() == (-3.0, 3.0)
        segments = [
            line.get_ydata()
            for line in ax.get_lines()
            if np.array_equal(line.get_xdata(), [0.0, 0.0])
        ]
        assert any(np.allclose(y, law.static_limits()) for y in segments)
        # the slip branches end at the static limits: T_c(0+) and -T_c(0-)
        branch_ends = [line.get_ydata()[[0, -1]] for line in ax.get_lines()[:2]]
        ends = np.concatenate(branch_ends)
        low, high = law.static_limits()
        assert np.isclose(ends, high).any() and np.isclose(ends, low).any()


def test_plot_friction_laws_rejects_bad_range():
    with pytest.raises(ValueError, match="omega_max must be > 0"):
        plot_friction_laws(NOMINAL, omega_max=0.0)


def test_plot_friction_laws_leaves_pyplot_alone():
    plt = pytest.importorskip("matplotlib.pyplot")
    before = plt.get_fignums()
    plot_friction_laws(NOMINAL, n=11)
    assert plt.get_fignums() == before
