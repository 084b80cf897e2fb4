"""Tyre files: a tyre's geometry, construction and pressure laws in YAML (schema in
config/tyres/README.md), read into a :class:`Tyre` and written back.

Every problem is one line naming the file and the key: a missing or unknown key, a value that
is not a number, a table whose pressures do not increase, a negative stiffness, a law that is not
positive somewhere inside its stated pressure range.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Any

from .envelope import EnvelopeTable
from .errors import RoughtracError
from .limits import check
from .text_file import printable, read_yaml
from .tyre import Tyre
from .tyre_laws import Law, LinearLaw, LogLaw, TableLaw, check_positive

FORMAT = "roughtrac-tyre 1"
CONSTRUCTION = {"radial": 7.0, "bias": 15.0}  # recovery constant A of xi = 1 - exp(-A D/H) (eq. 4.10)
# Each law: its key, the coefficient names of the thesis's form, the form, its unit.
LAWS: dict[str, tuple[tuple[str, str], type[LinearLaw] | type[LogLaw], str]] = {
    "stiffness": (("a", "b"), LinearLaw, "N/m: k_T = a + b·P (eq. 6.2)"),
    "contact_coefficient": (("c", "d"), LogLaw, "m/N^0.5: q = c·log10(P) + d (eq. 6.3)"),
    "damping_ratio": (("e", "f"), LogLaw, "1: ζ = e·log10(P) + f (eq. 6.4)"),
}
TOP = ("format", "name", "geometry", "construction", "recovery_constant", "pressure_range", *LAWS, "envelope", "fit")
GEOMETRY = ("outer_radius", "section_height", "width")
MAX_BYTES = 1 << 20


class _Reader:
    """Typed access to a parsed file, every error naming the file and the key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> RoughtracError:
        return RoughtracError(f"tyre file {self.source}: {key}: {message}")

    def mapping(self, node: Any, key: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(node, dict):
            raise self.fail(key, f"must be a mapping, got {type(node).__name__}")
        for name in node:
            if name not in allowed:
                near = difflib.get_close_matches(str(name), allowed, n=1)
                raise self.fail(f"{key}.{name}" if key else str(name),
                                "unknown key" + (f" (did you mean {near[0]!r}?)" if near else f"; expected one of {', '.join(allowed)}"))
        for name in required:
            if name not in node:
                raise self.fail(f"{key}.{name}" if key else name, "missing")
        return node

    def number(self, node: Any, key: str) -> float:
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            if isinstance(node, str):
                try:
                    node = float(node)  # YAML 1.1 reads 30e3 (no dot) as a string
                except ValueError:
                    raise self.fail(key, f"must be a number, got {printable(node, 40)!r}") from None
            else:
                raise self.fail(key, f"must be a number, got {type(node).__name__}")
        try:
            value = float(node)
        except OverflowError:  # an integer of hundreds of digits
            raise self.fail(key, f"must be finite, got an integer of {len(str(node))} digits") from None
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value}")
        return value

    def limited(self, node: Any, key: str, limit: str) -> float:
        """A number within LIMITS[limit]."""
        value = self.number(node, key)
        try:
            check(limit, value)
        except RoughtracError as exc:
            raise self.fail(key, "must" + str(exc).split(" must", 1)[1]) from None
        return value

    def numbers(self, node: Any, key: str, size: int | None = None) -> tuple[float, ...]:
        if not isinstance(node, list) or not node:
            raise self.fail(key, "must be a list of numbers")
        if size is not None and len(node) != size:
            raise self.fail(key, f"must hold {size} numbers, got {len(node)}")
        return tuple(self.number(v, f"{key}[{i}]") for i, v in enumerate(node))


def parse_tyre(data: Any, source: str = "<tyre>") -> Tyre:
    """The Tyre a parsed tyre file describes."""
    r = _Reader(source)
    top = r.mapping(data, "", TOP, ("format", "name", "geometry", "pressure_range", *LAWS))
    if top["format"] != FORMAT:
        raise r.fail("format", f"must be {FORMAT!r}, got {top['format']!r}")
    if not isinstance(top["name"], str) or not printable(top["name"]).strip():
        raise r.fail("name", "must be a non-empty string")
    geometry = r.mapping(top["geometry"], "geometry", GEOMETRY, GEOMETRY)
    values = {name: r.limited(geometry[name], f"geometry.{name}", f"tyre {name}") for name in GEOMETRY}
    if values["section_height"] >= values["outer_radius"]:
        raise r.fail("geometry.section_height", "must be below the outer radius")
    recovery = _recovery(r, top)
    if not isinstance(top["pressure_range"], list) or len(top["pressure_range"]) != 2:
        raise r.fail("pressure_range", "must be [low, high] in Pa")
    low, high = (r.limited(v, f"pressure_range[{i}]", "inflation pressure") for i, v in enumerate(top["pressure_range"]))
    if not low < high:
        raise r.fail("pressure_range", f"must be low < high, got {low:g}, {high:g}")
    laws = {key: _law(r, top[key], key, (low, high)) for key in LAWS}
    envelope = _envelope(r, top["envelope"]) if "envelope" in top else None
    return Tyre(outer_radius=values["outer_radius"], section_height=values["section_height"], width=values["width"],
                recovery_constant=recovery, pressure_range=(low, high), name=printable(top["name"]).strip(),
                stiffness_law=laws["stiffness"], contact_law=laws["contact_coefficient"], damping_law=laws["damping_ratio"],
                envelope_table=envelope)


def _recovery(r: _Reader, top: dict[str, Any]) -> float:
    if "recovery_constant" in top:
        return r.limited(top["recovery_constant"], "recovery_constant", "tyre recovery_constant")
    if "construction" not in top:
        raise r.fail("construction", "missing (radial or bias; or give recovery_constant)")
    if top["construction"] not in CONSTRUCTION:
        raise r.fail("construction", f"must be radial or bias, got {top['construction']!r}")
    return CONSTRUCTION[top["construction"]]


def _law(r: _Reader, node: Any, key: str, pressure_range: tuple[float, float]) -> Law:
    names, form, _ = LAWS[key]
    if isinstance(node, dict) and "pressure" in node:
        table = r.mapping(node, key, ("pressure", "value", "outside"), ("pressure", "value"))
        pressures = r.numbers(table["pressure"], f"{key}.pressure")
        values_ = r.numbers(table["value"], f"{key}.value", len(pressures))
        outside = table.get("outside", "refuse")
        law: Law
        try:
            law = TableLaw(pressures, values_, str(outside), name=key)
        except RoughtracError as exc:
            raise r.fail(key, str(exc).split(": ", 1)[-1]) from None
    else:
        coeff = r.mapping(node, key, names, names)
        law = form(r.number(coeff[names[0]], f"{key}.{names[0]}"), r.number(coeff[names[1]], f"{key}.{names[1]}"))
    try:
        check_positive(law, pressure_range, key, f"tyre {key}")  # bounded as its tyre_{key} parameter is
    except RoughtracError as exc:
        raise r.fail(key, str(exc).split(": ", 1)[-1]) from None
    return law


def _envelope(r: _Reader, node: Any) -> EnvelopeTable:
    table = r.mapping(node, "envelope", ("pressure", "a", "b"), ("pressure", "a", "b"))
    pressures = r.numbers(table["pressure"], "envelope.pressure")
    if any(p <= 0.0 for p in pressures) or any(q <= p for p, q in zip(pressures, pressures[1:])):
        raise r.fail("envelope.pressure", "must be positive and strictly increasing")
    columns = {}
    for name in ("a", "b"):
        values = table[name]
        if not isinstance(values, list) or len(values) != len(pressures):
            raise r.fail(f"envelope.{name}", f"must be a list of {len(pressures)} numbers, one per pressure")
        columns[name] = [r.limited(v, f"envelope.{name}[{i}]", f"envelope constant {name}") for i, v in enumerate(values)]
    return tuple(zip(pressures, columns["a"], columns["b"]))


def load_tyre(path: str | Path) -> Tyre:
    """Read a tyre file (YAML)."""
    p = Path(path)
    data = read_yaml(p, "tyre file", MAX_BYTES)
    return parse_tyre(data, str(p))


def tyre_document(tyre: Tyre, fit: dict[str, Any] | None = None) -> dict[str, Any]:
    """The tyre file's mapping of ``tyre`` (its laws, not any single-value overrides)."""
    construction = {v: k for k, v in CONSTRUCTION.items()}.get(tyre.recovery_constant)
    doc: dict[str, Any] = {"format": FORMAT, "name": tyre.name,
                           "geometry": {"outer_radius": tyre.outer_radius, "section_height": tyre.section_height,
                                        "width": tyre.width}}
    if construction is not None:
        doc["construction"] = construction
    else:
        doc["recovery_constant"] = tyre.recovery_constant
    doc["pressure_range"] = list(tyre.pressure_range)
    for key, law in (("stiffness", tyre.stiffness_law), ("contact_coefficient", tyre.contact_law),
                     ("damping_ratio", tyre.damping_law)):
        doc[key] = law.as_dict(LAWS[key][0])
    if tyre.envelope_table:
        p, a, b = (list(column) for column in zip(*tyre.envelope_table))
        doc["envelope"] = {"pressure": p, "a": a, "b": b}
    if fit:
        doc["fit"] = fit
    return doc


def dump_tyre(tyre: Tyre, fit: dict[str, Any] | None = None, comment: str = "") -> str:
    """The YAML text of ``tyre`` (and what its fit measured), ``comment`` lines on top."""
    import yaml

    head = "".join(f"# {line}\n" for line in comment.splitlines())
    return head + yaml.safe_dump(tyre_document(tyre, fit), sort_keys=False, default_flow_style=None, width=100)
