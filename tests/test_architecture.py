"""The package's shape, held by tests (docs/architecture.md): layers, one declaration of each
setting, the package sources a job depends on, module sizes, no private names across modules."""

from __future__ import annotations

import ast
import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from stickslip.workflow import module_imports, package_sources

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "src" / "stickslip"
SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"

#: The science: compute and read/write result files; never draw, never render.
SCIENCE = ("model", "simulate", "thresholds", "logs", "signals", "weakform", "identify",
           "experiment", "continuation", "discrepancy", "rig", "results", "config", "workflow")
#: What the science must not import.
PRESENTATION = ("matplotlib", "jinja2", "stickslip.report")


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("module", SCIENCE)
def test_science_imports_no_figure_or_report_code(module: str) -> None:
    code = (f"import sys, stickslip.{module}; "
            f"print([m for m in {PRESENTATION!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", f"stickslip.{module} imports {out}"


# -- settings declared once ----------------------------------------------------------------------
def _settings_classes() -> dict[str, type]:
    from stickslip.continuation import ContinuationSettings
    from stickslip.discrepancy import DiscrepancySettings
    from stickslip.experiment import ExperimentSettings
    from stickslip.identify import IdentificationSettings
    from stickslip.logs import LoaderSettings

    return {"identification": IdentificationSettings, "discrepancy": DiscrepancySettings,
            "experiment": ExperimentSettings, "continuation": ContinuationSettings,
            "loader": LoaderSettings}


#: Keys of a config block that are not fields of its settings class, and fields that are not
#: keys, each with the reason (the only differences allowed).
NOT_SETTINGS = {
    "experiment": {"timeseries_u_c": "a figure option", "timeseries_count": "a figure option"},
    "continuation": {"friction_variants": "the variants to compute, not how",
                     "amplitude_voltages": "a report option"},
}
NOT_IN_CONFIG = {"loader": {"u_range": "from the config's amplifier block"}}


def _default(field: dataclasses.Field):
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return dataclasses.MISSING


@pytest.mark.parametrize("block", ["identification", "discrepancy", "experiment",
                                   "continuation", "loader"])
def test_schema_and_settings_declare_the_same_keys_and_defaults(block: str) -> None:
    schema = yaml.safe_load(SCHEMA.read_text())["properties"][block]["properties"]
    cls = _settings_classes()[block]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    only_schema = set(schema) - set(fields) - set(NOT_SETTINGS.get(block, {}))
    only_class = set(fields) - set(schema) - set(NOT_IN_CONFIG.get(block, {}))
    assert not only_schema and not only_class, (
        f"{block}: keys only in the schema {sorted(only_schema)}, only in "
        f"{cls.__name__} {sorted(only_class)}")
    for name in set(schema) & set(fields):
        declared, default = schema[name].get("default"), _default(fields[name])
        if isinstance(default, tuple | list):
            default = list(default)
        if isinstance(declared, list):
            declared = list(declared)
        assert declared == default, (f"{block}.{name}: schema default {declared!r}, "
                                     f"{cls.__name__} default {default!r}")


# -- the package sources of a job ----------------------------------------------------------------
def test_relative_imports_inside_subpackages_are_followed(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    for name in ("__init__.py", "workflow.py", "top.py", "sub/__init__.py", "sub/b.py",
                 "sub/c.py"):
        (pkg / name).write_text("")
    (pkg / "sub" / "a.py").write_text("from .b import x\nfrom . import c\nfrom ..top import y\n")
    assert module_imports(pkg / "sub" / "a.py", pkg) == {"sub", "sub.b", "sub.c", "top"}
    files = {Path(p).relative_to(pkg).as_posix() for p in package_sources(["sub.a"], pkg)}
    assert files == {"__init__.py", "workflow.py", "top.py", "sub/__init__.py", "sub/a.py",
                     "sub/b.py", "sub/c.py"}


def test_every_workflow_script_imports_existing_modules() -> None:
    for script in sorted((REPO / "workflow" / "scripts").glob("*.py")):
        tree = ast.parse(script.read_text())
        named = {n.module.removeprefix("stickslip.") for n in ast.walk(tree)
                 if isinstance(n, ast.ImportFrom) and (n.module or "").startswith("stickslip.")}
        assert named <= module_imports(script), (script.name, named - module_imports(script))


# -- sizes and names -----------------------------------------------------------------------------
def test_no_module_over_800_lines() -> None:
    long = {p.relative_to(PACKAGE).as_posix(): n for p in _modules()
            if (n := len(p.read_text().splitlines())) > 800}
    assert not long, long


def test_no_private_name_crosses_a_module() -> None:
    """``from .x import _name`` or ``x._name`` of another module of the package: a concept
    that two modules share is public in one of them."""
    crossing = []
    for path in _modules():
        tree = ast.parse(path.read_text())
        modules = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith(
                    "stickslip")):
                crossing += [f"{path.name}: from {node.module} import {a.name}"
                             for a in node.names if a.name.startswith("_")
                             and not a.name.startswith("__")]
                modules.update(a.asname or a.name for a in node.names)
            elif isinstance(node, ast.Import):
                modules.update(a.asname or a.name.split(".")[0] for a in node.names
                               if a.name.startswith("stickslip"))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in modules and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                crossing.append(f"{path.name}: {node.value.id}.{node.attr}")
    assert not crossing, crossing
