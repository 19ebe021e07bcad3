"""``condition.yaml``, the condition's metadata: YAML read strictly (keys given twice, values
that cannot be constructed) and every key checked (:func:`read_info`), ``known`` against the
model's parameters and units (:data:`stickslip.model.UNITS`)."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import yaml

from ..model import UNITS
from .condition import ConditionInfo
from .files import read_folder_file
from .messages import Collector, cut, g6, quote
from .settings import LoaderSettings
from .vocabulary import ANGLE_ZEROS, CONDITION_FILE, REQUIRED_KEYS

__all__ = ["read_info"]

#: Parameters of ``known`` that do not carry the common torque/inertia scale (eq. 1 is
#: invariant under multiplying all torques and inertias by one factor; these two are not).
_SCALE_FREE = frozenset({"omega_sl", "delta_sl"})
#: ``known`` parameters that must be > 0 (as in :class:`stickslip.model.Parameters`).
_POSITIVE = frozenset({"J_u", "J_A", "k_theta", "k_m", "omega_sl", "delta_sl"})
_ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def _is_number(x: Any) -> bool:
    """A plain finite number (an integer beyond the float range is not)."""
    if not isinstance(x, int | float) or isinstance(x, bool):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


class _YamlLoader(yaml.SafeLoader):
    """Safe YAML that records keys given twice in one mapping (``duplicates``: key, first
    line, second line), which PyYAML would resolve silently by keeping the last value."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.duplicates: list[tuple[Any, int, int]] = []

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep=deep)
        except ValueError as err:  # a date such as 2006-13-45, an integer of 5000 digits
            reason = str(err).split(";")[0]
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"{cut(reason, 100)}: {quote(node.value)}; quote the value if it is text",
                node.start_mark,
            ) from None

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # keys merged in with <<: may be overridden, on purpose
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                if key in seen:
                    self.duplicates.append((key, seen[key], line))
                else:
                    seen[key] = line
            except TypeError:
                continue  # an unhashable key: the base class reports it
        return super().construct_mapping(node, deep=deep)


#: What :func:`_load_yaml` returns for a file that is not YAML.
_NOT_YAML = object()


def _load_yaml(text: str, path: Path, out: Collector) -> Any:
    """YAML ``text`` parsed (:data:`_NOT_YAML` if it cannot be); problems added: the syntax,
    and every key given twice."""
    loader = _YamlLoader(text)
    try:
        data = loader.get_single_data()
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(err, "problem", None) or str(err)
        out.add(path, where, f"is not valid YAML ({cut(problem, 200)})")
        return _NOT_YAML
    finally:
        loader.dispose()
    for key, first, again in loader.duplicates:
        out.add(
            path,
            f"line {again}",
            f"key {quote(key)} is given twice (first at line {first}); YAML would keep the "
            "last value without a word: delete the one that is wrong",
        )
    return data


def read_info(
    folder: Path, root: Path, s: LoaderSettings, out: Collector
) -> ConditionInfo | None:
    path = folder / CONDITION_FILE
    text = read_folder_file(
        folder, root, CONDITION_FILE, f"keys {', '.join(REQUIRED_KEYS)} (and optional notes)",
        s, out,
    )
    if text is None:
        return None
    n_before = len(out.problems)
    data = _load_yaml(text, path, out)
    if data is _NOT_YAML:
        return None
    if data is None:
        out.add(
            path, None, f"is empty; expected a YAML mapping with keys {', '.join(REQUIRED_KEYS)}"
        )
        return None
    if not isinstance(data, dict):
        out.add(
            path,
            None,
            f"must be a YAML mapping of keys {', '.join(REQUIRED_KEYS)}, got {type(data).__name__}",
        )
        return None
    for key in REQUIRED_KEYS:
        if key not in data:
            out.add(
                path, f"key {key!r}", "missing (required keys: " + ", ".join(REQUIRED_KEYS) + ")"
            )

    cid = data.get("id")
    if "id" in data:
        if cid is None:
            out.add(path, "key 'id'", f"is empty; expected the folder's name, id: {folder.name}")
        elif not isinstance(cid, str):
            out.add(
                path,
                "key 'id'",
                f"must be a string (quote it, id: '{folder.name}'), got {type(cid).__name__} "
                f"{quote(cid)}",
            )
        elif cid != folder.name:
            out.add(
                path,
                "key 'id'",
                f"is {quote(cid)} but the folder is named {folder.name!r}; they "
                "must be equal (rename the folder or change id)",
            )
        elif not _ID_PATTERN.match(cid):
            out.add(
                path,
                "key 'id'",
                f"{quote(cid)} may contain only letters, digits, '_', '.', '-' "
                "and must start with a letter or digit (it names output paths)",
            )

    force = data.get("normal_force_N")
    if "normal_force_N" in data and not (_is_number(force) and force > 0):
        out.add(
            path,
            "key 'normal_force_N'",
            f"must be a positive number (the brake's normal force in N), got {quote(force)}",
        )

    temp = data.get("temperature_C")
    if "temperature_C" in data:
        if not (isinstance(temp, list | tuple) and len(temp) == 2 and all(map(_is_number, temp))):
            out.add(
                path,
                "key 'temperature_C'",
                f"must be a pair [low, high] of numbers in degC "
                f"(write [20, 20] for a single value), got {quote(temp)}",
            )
        elif temp[0] > temp[1]:
            out.add(
                path,
                "key 'temperature_C'",
                f"low {g6(temp[0])} > high {g6(temp[1])}; expected [low, high] with low <= high",
            )
        elif temp[0] <= -273.15:
            out.add(
                path, "key 'temperature_C'", f"{quote(temp)} is below absolute zero; expected degC"
            )

    lub = data.get("lubricant")
    if "lubricant" in data and not (isinstance(lub, str) and lub.strip()):
        out.add(
            path,
            "key 'lubricant'",
            f"must be a non-empty string (e.g. 'ondina oil 68', or "
            f"'none' for a dry contact), got {quote(lub)}",
        )

    known = data.get("known")
    if "known" in data:
        _check_known(path, known, out)

    notes = data.get("notes", "")
    if notes is None:
        notes = ""
    if not isinstance(notes, str):
        out.add(path, "key 'notes'", f"must be text, got {type(notes).__name__}")

    angle_zero = data.get("angle_zero")
    if angle_zero is not None and angle_zero not in ANGLE_ZEROS:
        out.add(path, "key 'angle_zero'",
                f"must be one of {', '.join(ANGLE_ZEROS)} (per_run: each run's angles counted "
                f"from a zero of its own, as incremental encoders reset at each run; shared: "
                f"one zero for every run), got {quote(angle_zero)}")

    if len(out.problems) > n_before:
        return None
    extra = {k: v for k, v in data.items() if k not in (*REQUIRED_KEYS, "notes", "angle_zero")}
    return ConditionInfo(
        id=cid,
        normal_force_N=float(force),
        temperature_C=(float(temp[0]), float(temp[1])),
        lubricant=lub,
        known={str(k): float(v) for k, v in known.items()},
        notes=notes,
        angle_zero=angle_zero,
        path=folder,
        extra=extra,
    )


def _check_known(path: Path, known: Any, out: Collector) -> None:
    names = ", ".join(UNITS)
    if not isinstance(known, dict):
        got = quote(known) if known is None else f"{type(known).__name__} {quote(known)}"
        out.add(
            path,
            "key 'known'",
            f"must be a mapping of parameter name to number (e.g. known: {{k_m: 4.3228}}), "
            f"got {got}",
        )
        return
    for key, value in known.items():
        where = f"key 'known.{cut(str(key))}'"
        if key not in UNITS:
            out.add(path, where, f"unknown parameter {quote(key)}; expected one of: {names}")
        elif not _is_number(value):
            out.add(path, where, f"must be a finite number in {UNITS[key]}, got {quote(value)}")
        elif key in _POSITIVE and value <= 0:
            out.add(path, where, f"must be > 0 [{UNITS[key]}], got {quote(value)}")
    if not any(k in UNITS and k not in _SCALE_FREE for k in known):
        out.add(
            path,
            "key 'known'",
            "must fix at least one parameter that carries the torque "
            "scale (e.g. k_m [N m/V] from the motor's datasheet): from motion data alone, "
            "torques and inertias are identifiable only up to one common factor; got "
            f"{quote(known)}",
        )
