"""A batch dataset on disk (one folder, readable as Parquet by pyarrow, pandas, polars, DuckDB):

    OUT/roughtrac-batch.json   what made it (format, roughtrac version)
    OUT/windows/               one row per window of each wheel
    OUT/vehicles/              one row per vehicle state (bags replayed as a vehicle)
    OUT/bags/                  one summary row per bag, with the parameters it was replayed with
    OUT/failures/              a bag that could not be replayed, with its one-line reason

A bag's replay first writes ``<table>/<bag id>.parquet`` files, its summary last: the summary
marks the bag done and names, with their SHA-256, the windows and vehicles files it describes.
At the end of a batch the per-bag files are compacted into one ``part-*.parquet`` per table, so
10 000 bags do not leave 40 000 small files. Every file is written under a temporary name and
renamed into place, and a summary is believed only if the files it names have its digests: an
interrupted batch (or compaction) leaves whole bags only, and a bag with no believable summary
is replayed by the next run. Each table folder holds ``_schema.parquet``, no rows and every
column, so a glob over an empty table still reads.

Columns: a missing value is null (not NaN); ``stamp``, ``log_time`` and ``written`` are UTC
timestamps [ns] (ROS time); every column's unit is in its field metadata (``unit``) and, for
all columns, in the schema metadata (``roughtrac.units``, JSON).
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import re
import time
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..graph.config import ALL as PARAMETERS
from ..model.errors import RoughtracError

FORMAT = "roughtrac-batch 2"
MARKER = "roughtrac-batch.json"
TABLES = ("windows", "vehicles", "bags", "failures")
SCHEMA_FILE = "_schema.parquet"
PART = "part-"
PARAM = "param_"  # prefix of a parameter's column in bags

# (name, kind, unit): kind is str, int, float, time (UTC timestamp [ns]) or bool
_WINDOW = (
    ("bag", "str", ""), ("bag_id", "str", ""), ("vehicle", "str", ""), ("wheel", "str", ""), ("sequence", "int", "1"),
    ("stamp", "time", "ns"), ("log_time", "time", "ns"), ("distance", "float", "m"),
    ("iso_class", "str", ""), ("gd_n0", "float", "m^3"), ("road_go", "float", "m^3"), ("road_n", "float", "1"),
    ("iri", "float", "m/km"), ("speed", "float", "m/s"), ("pressure", "float", "Pa"), ("slip", "float", "1"),
    ("torque", "float", "N m"), ("omega", "float", "rad/s"), ("dbp_mean", "float", "N"), ("dbp_std", "float", "N"),
    ("eta", "float", "1"), ("eta_n", "float", "1"), ("measured_dbp_mean", "float", "N"), ("measured_dbp_std", "float", "N"),
    ("measured_eta", "float", "1"), ("measured_eta_n", "float", "1"), ("validity", "str", ""),
    ("validity_reasons", "str", ""), ("lift_off_probability", "float", "1"), ("dbp_std_nonlinear", "float", "N"),
    ("advised_slip", "float", "1"), ("advised_pressure", "float", "Pa"),
)
_VEHICLE = (
    ("bag", "str", ""), ("bag_id", "str", ""), ("vehicle", "str", ""), ("vehicle_name", "str", ""), ("sequence", "int", "1"),
    ("stamp", "time", "ns"), ("log_time", "time", "ns"), ("eta_n", "float", "1"), ("eta", "float", "1"),
    ("power_out", "float", "W"), ("power_in", "float", "W"), ("driven_wheels", "int", "1"), ("speed", "float", "m/s"),
    ("validity", "str", ""),
)
_BAG = (
    ("bag", "str", ""), ("bag_id", "str", ""), ("vehicle", "str", ""), ("windows", "int", "1"), ("wheels", "int", "1"),
    ("vehicle_states", "int", "1"), ("messages", "int", "1"), ("bag_seconds", "float", "s"), ("wall_seconds", "float", "s"),
    ("real_time_factor", "float", "1"), ("road_class", "str", ""), ("eta_n_mean", "float", "1"),
    ("eta_n_min", "float", "1"), ("eta_n_max", "float", "1"), ("measured_eta_n_mean", "float", "1"),
    ("vehicle_eta_n_mean", "float", "1"), ("iri_mean", "float", "m/km"), ("invalid_share", "float", "1"),
    ("pressure_mean", "float", "Pa"), ("speed_mean", "float", "m/s"), ("integrity_warning", "str", ""),
    ("mount", "str", ""), ("fingerprint", "str", ""), ("params", "str", ""), ("roughtrac", "str", ""),
    ("windows_file", "str", ""), ("windows_digest", "str", ""), ("vehicles_file", "str", ""),
    ("vehicles_digest", "str", ""), ("written", "time", "ns"),
)
_FAILURE = (("bag", "str", ""), ("bag_id", "str", ""), ("vehicle", "str", ""), ("error", "str", ""), ("written", "time", "ns"))


def _unit(description: str) -> str:
    found = re.search(r"\[([^\]]+)\]", description)
    return found.group(1) if found else ""


def _param_columns() -> tuple[tuple[str, str, str], ...]:
    """A column per graph parameter, typed as its default (a list as text)."""
    out = []
    for name, spec in sorted(PARAMETERS.items()):
        d = spec.default
        kind = "bool" if isinstance(d, bool) else "int" if isinstance(d, int) else "float" if isinstance(d, float) else "str"
        out.append((PARAM + name, kind, _unit(spec.description)))
    return tuple(out)


COLUMNS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "windows": _WINDOW, "vehicles": _VEHICLE, "bags": _BAG + _param_columns(), "failures": _FAILURE}


def param_values(values: dict[str, Any]) -> dict[str, Any]:
    """The parameters as the bags table's columns (beside their digest, ``params``)."""
    out: dict[str, Any] = {}
    for name, _, _ in COLUMNS["bags"]:
        if name.startswith(PARAM):
            v = values.get(name[len(PARAM):])
            out[name] = ", ".join(map(str, v)) if isinstance(v, (list, tuple)) else v
    return out


def schema(table: str) -> Any:
    """The pyarrow schema of ``table``: types, units (field and schema metadata)."""
    import pyarrow as pa

    types = {"str": pa.string(), "int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(),
             "time": pa.timestamp("ns", tz="UTC")}
    fields = [pa.field(name, types[kind], metadata={"unit": unit} if unit else None) for name, kind, unit in COLUMNS[table]]
    units = {name: unit for name, _, unit in COLUMNS[table] if unit}
    return pa.schema(fields, metadata={"roughtrac.units": json.dumps(units), "roughtrac.format": FORMAT})


def _cell(value: Any, kind: str) -> Any:
    """A row's value as its column holds it: NaN and None are null; times are integer ns."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    if kind == "time":
        return int(value)
    return value


def _arrow(table: str, rows: list[dict[str, Any]]) -> Any:
    import pyarrow as pa

    names = [name for name, _, _ in COLUMNS[table]]
    for row in rows:
        if set(row) != set(names):
            extra, missing = sorted(set(row) - set(names)), sorted(set(names) - set(row))
            raise RoughtracError(f"{table} row does not match its schema: extra {extra}, missing {missing}")
    kinds = {name: kind for name, kind, _ in COLUMNS[table]}
    return pa.Table.from_pylist([{k: _cell(r[k], kinds[k]) for k in names} for r in rows], schema=schema(table))


def bag_id(bag: str | Path) -> str:
    """A stable file name for ``bag``: its name and a hash of its resolved path."""
    path = Path(os.path.realpath(bag))  # Path.resolve raises on a link loop, which is a bag that fails
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", path.name)[:60] or "bag"
    return f"{safe}-{hashlib.sha1(str(path).encode()).hexdigest()[:10]}"


def fingerprint(bag: str | Path) -> str:
    """Size and modification time of every file of ``bag``: a changed bag is replayed again."""
    path = Path(bag)
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    h = hashlib.sha1()
    for f in files:
        try:
            st = f.stat()
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise RoughtracError(f"{f}: a symbolic link loop, not a bag") from None
            raise
        h.update(f"{f.name}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()[:16]


def params_digest(values: dict[str, Any], vehicle_file: str | None) -> str:
    """The parameters (and vehicle file) a bag was replayed with: other ones replay it again."""
    text = json.dumps(values, sort_keys=True, default=str) + (Path(vehicle_file).read_text() if vehicle_file else "")
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def check_output(out: str | Path) -> Path:
    """Refuse ``out`` unless it is new, an empty folder, or a dataset of this format (creating nothing)."""
    root = Path(out)
    if root.exists():
        if not root.is_dir():
            raise RoughtracError(f"batch output {root} exists and is not a folder")
        marker = root / MARKER
        if not marker.exists() and any(root.iterdir()):
            raise RoughtracError(f"batch output {root} is a folder that is not a roughtrac batch dataset: "
                                 "give a new or empty folder, or an earlier batch's")
        if marker.exists():
            try:
                made = json.loads(marker.read_text()).get("format")
            except (OSError, ValueError, AttributeError):
                made = None
            if made != FORMAT:
                raise RoughtracError(f"batch output {root} is a dataset of format {made!r}, not {FORMAT!r}: "
                                     "give a new folder (its columns changed)")
    return root


def prepare(out: str | Path) -> Path:
    """Create (or check) the dataset folder ``out``, each table with its schema file."""
    from .. import __version__

    root = check_output(out)
    marker = root / MARKER
    for table in TABLES:
        (root / table).mkdir(parents=True, exist_ok=True)
        if not (root / table / SCHEMA_FILE).exists():
            _write_arrow(root / table / SCHEMA_FILE, _arrow(table, []))
    if not marker.exists():
        _write_bytes(marker, json.dumps({"format": FORMAT, "roughtrac": __version__}).encode())
    return root


def is_dataset(path: str | Path) -> bool:
    """Whether ``path`` is a batch dataset folder."""
    return (Path(path) / MARKER).is_file()


def _temporary(target: Path) -> Path:
    return target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")


def _write_bytes(target: Path, data: bytes) -> None:
    tmp = _temporary(target)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def _write_arrow(target: Path, table: Any) -> Path:
    import pyarrow.parquet as pq

    tmp = _temporary(target)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target


def write_table(root: Path, table: str, ident: str, rows: list[dict[str, Any]]) -> Path:
    """Write ``rows`` as ``root/table/ident.parquet``, atomically (temporary name, then rename)."""
    return _write_arrow(root / table / f"{ident}.parquet", _arrow(table, rows))


def remove(root: Path, table: str, ident: str) -> None:
    """Drop a bag's own file of ``table`` (an old result once it fails)."""
    path = root / table / f"{ident}.parquet"
    if path.exists():
        path.unlink()


def file_digest(root: Path, table: str, name: str) -> str:
    """SHA-256 of ``root/table/name`` ('' if there is none)."""
    from ..outputs import file_digest as digest

    path = root / table / name
    return digest(path) if name and path.is_file() else ""


def now_ns() -> int:
    """The time a row is written [ns since the epoch]: the newest row of a bag wins."""
    return time.time_ns()


def plain(table: Any) -> Any:
    """``table`` with its timestamp columns as integer ns: pyarrow's to_pylist refuses a stamp it
    cannot hold in a datetime (µs) without pandas."""
    import pyarrow as pa

    for i, f in enumerate(table.schema):
        if pa.types.is_timestamp(f.type):
            table = table.set_column(i, f.name, table.column(i).cast(pa.int64()))
    return table


def _rows(path: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    try:
        return list(plain(pq.read_table(path)).to_pylist())
    except Exception:
        return []  # unreadable: as if absent (its bags are replayed again)


def _stamp(value: Any) -> int:
    """A ``written`` cell (integer ns, see ``plain``); 0 if missing."""
    if value is None:
        return 0
    return int(value)


def _newer(row: dict[str, Any], file: str, old: tuple[dict[str, Any], str] | None) -> bool:
    """Whether ``row`` (from ``file``) replaces ``old``: written later; on a tie (a compaction
    that did not finish removing what it merged) a part over a bag's own file, a later part
    over an earlier one."""
    if old is None:
        return True
    key = (_stamp(row["written"]), file.startswith(PART), file)
    return key > (_stamp(old[0]["written"]), old[1].startswith(PART), old[1])


@dataclass
class Index:
    """The believable state of a dataset: each bag's newest summary (its windows and vehicles
    files there with its digests) or failure, whichever was written last, and the file it is in."""

    summaries: dict[str, dict[str, Any]]
    failures: dict[str, dict[str, Any]]
    source: dict[tuple[str, str], str]  # (table, bag id) → the file its current row is in
    singles: dict[str, set[str]]  # table → bag ids with their own (uncompacted) file

    @classmethod
    def load(cls, root: Path) -> Index:
        digests: dict[tuple[str, str], str] = {}  # a part file is hashed once, however many bags it holds

        found: dict[str, dict[str, tuple[dict[str, Any], str]]] = {"bags": {}, "failures": {}}
        for table, best in found.items():
            for path in _files(root, table):
                for row in _rows(path):
                    if "bag_id" not in row or (table == "bags" and not _vouched(root, row, digests)):
                        continue
                    if _newer(row, path.name, best.get(row["bag_id"])):
                        best[row["bag_id"]] = (row, path.name)
        for ident in set(found["bags"]) & set(found["failures"]):  # the later of the two holds
            if _stamp(found["failures"][ident][0]["written"]) > _stamp(found["bags"][ident][0]["written"]):
                del found["bags"][ident]
            else:
                del found["failures"][ident]
        source = {(t, i): f for t, best in found.items() for i, (_, f) in best.items()}
        singles = {t: {p.stem for p in _files(root, t) if not p.name.startswith(PART)} for t in TABLES}
        return cls({i: r for i, (r, _) in found["bags"].items()}, {i: r for i, (r, _) in found["failures"].items()},
                   source, singles)

    def done(self, ident: str, fp: str, params: str) -> bool:
        """Whether the bag ``ident`` is in the dataset, from the same files and parameters."""
        row = self.summaries.get(ident)
        return row is not None and bool(row["fingerprint"] == fp and row["params"] == params)


def _files(root: Path, table: str) -> Iterable[Path]:
    return sorted(p for p in (root / table).glob("*.parquet") if p.name != SCHEMA_FILE)


def done(root: Path, ident: str, fp: str, params: str) -> bool:
    """Whether the bag ``ident``'s own summary (not yet compacted) says it is done, from the same
    files and parameters; a compacted bag is found by ``Index``."""
    path = root / "bags" / f"{ident}.parquet"
    if not path.exists():
        return False
    rows = _rows(path)
    if len(rows) != 1:
        return False
    row = rows[0]
    return _vouched(root, row, {}) and bool(row["fingerprint"] == fp and row["params"] == params)


def _vouched(root: Path, row: dict[str, Any], digests: dict[tuple[str, str], str]) -> bool:
    """Whether the files a summary ``row`` names are there with its digests (``digests``: those
    already computed, by (table, file))."""
    for table in ("windows", "vehicles"):
        name = row.get(f"{table}_file") or ""
        if name and (table, name) not in digests:
            digests[(table, name)] = file_digest(root, table, name)
        if (row.get(f"{table}_digest") or "") != (digests[(table, name)] if name else ""):
            return False
    return True


def _select(root: Path, table: str, by_file: dict[str, list[str]]) -> Any:
    """The rows of ``table`` of the given bags, each from the file its summary names."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    parts = []
    for name in sorted(by_file):
        t = pq.read_table(root / table / name)
        parts.append(t.filter(pc.is_in(t["bag_id"], value_set=pa.array(by_file[name]))))
    return pa.concat_tables(parts).cast(schema(table)) if parts else schema(table).empty_table()


def _by_file(rows: Iterable[dict[str, Any]], table: str) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for r in rows:
        if r[f"{table}_file"]:
            out.setdefault(r[f"{table}_file"], []).append(r["bag_id"])
    return out


def compact(root: Path) -> int:
    """Merge the per-bag files into one part per table; how many bags the new part holds.

    Normally only the bags' own files are merged. When a part holds a row that is no longer a
    bag's newest (the bag was replayed again, or failed since), every current row of that table
    (summaries with their data, or failures) is rewritten into the new part and the old parts
    go, so a plain glob over a folder never counts a bag twice. Files no summary vouches for (an
    interrupted replay's) are removed. Crash-safe: the new part is written first (data, then the
    summaries naming it), and only then is anything removed, so every moment holds one
    believable copy of each bag at least."""
    import pyarrow as pa

    index = Index.load(root)
    parts = {t: sorted(p.name for p in _files(root, t) if p.name.startswith(PART)) for t in TABLES}
    # A part is stale when it holds a row that is not its bag's current one.
    stale = {t: any(index.source.get((t, r.get("bag_id", ""))) != name for name in parts[t] for r in _rows(root / t / name))
             for t in ("bags", "failures")}
    if stale["bags"]:
        take = sorted(index.summaries)
    else:
        take = sorted(i for i in index.singles["bags"] if index.source.get(("bags", i)) == f"{i}.parquet")
    if stale["failures"]:
        failed = sorted(index.failures)
    else:
        failed = sorted(i for i in index.singles["failures"] if index.source.get(("failures", i)) == f"{i}.parquet")
    if len(take) + len(failed) < 2 and not any(stale.values()):
        take, failed = [], []  # nothing worth a part; what an interrupted compaction left is still tidied
    part = f"{PART}{time.time_ns()}-{uuid.uuid4().hex[:8]}.parquet"
    summaries = [dict(index.summaries[i]) for i in take]
    for table in ("windows", "vehicles"):
        by_file = _by_file(summaries, table)
        if by_file:
            _write_arrow(root / table / part, _select(root, table, by_file))
        digest = file_digest(root, table, part)
        for row in summaries:
            if row[f"{table}_file"]:
                row[f"{table}_file"], row[f"{table}_digest"] = part, digest
    if summaries:
        _write_arrow(root / "bags" / part, pa.Table.from_pylist(summaries, schema=schema("bags")))
    if failed:
        rows = [index.failures[i] for i in failed]
        _write_arrow(root / "failures" / part, pa.Table.from_pylist(rows, schema=schema("failures")))
    # The new part is whole: now what it replaces goes, summaries before the data they name.
    named = {(t, r[f"{t}_file"]) for r in summaries + [r for i, r in index.summaries.items() if i not in take]
             for t in ("windows", "vehicles") if r[f"{t}_file"]}
    for table in ("bags", "failures", "windows", "vehicles"):
        for path in _files(root, table):
            if path.name == part:
                continue
            if path.name.startswith(PART) and table in ("bags", "failures"):
                if stale[table]:
                    path.unlink()  # every current row of it is in the new part
            elif table in ("bags", "failures"):
                if path.stem in (take if table == "bags" else failed) or index.source.get((table, path.stem)) != path.name:
                    path.unlink()  # compacted, or not the bag's current row
            elif (table, path.name) not in named:
                path.unlink()  # superseded, compacted, or no summary vouches for it
    return len(take) + len(failed)


def read_dataset(out: str | Path) -> dict[str, Any]:
    """The dataset's tables (pyarrow Tables): each bag's believable summary, its windows and
    vehicle rows, and the bags whose last replay failed."""
    import pyarrow as pa

    root = Path(out)
    if not is_dataset(root):
        raise RoughtracError(f"{root} is not a roughtrac batch dataset (no {MARKER})")
    check_output(root)
    index = Index.load(root)
    rows = sorted(index.summaries.values(), key=lambda r: r["bag_id"])
    failures = sorted(index.failures.values(), key=lambda r: r["bag_id"])
    return {"windows": _select(root, "windows", _by_file(rows, "windows")),
            "vehicles": _select(root, "vehicles", _by_file(rows, "vehicles")),
            "bags": pa.Table.from_pylist(rows, schema=schema("bags")),
            "failures": pa.Table.from_pylist(failures, schema=schema("failures"))}
