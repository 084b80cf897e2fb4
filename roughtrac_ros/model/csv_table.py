"""Numeric CSV tables with named columns (tyre test files): one header line naming the columns,
then one row of numbers each; '#' lines are comments. Errors name the file, line and column."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .errors import RoughtracError
from .text_file import read_text

MAX_BYTES = 64 << 20
MAX_ROWS = 2_000_000


def read_columns(path: str | Path, columns: tuple[str, ...], what: str) -> dict[str, np.ndarray]:
    """The named ``columns`` of the CSV at ``path`` (others ignored), as float arrays."""
    p = Path(path)
    text = read_text(p, what, MAX_BYTES, encoding="utf-8-sig")
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise RoughtracError(f"{what} {p}: empty (expected a header {','.join(columns)} and rows of numbers)")
    header_line, header = lines[0]
    names = [n.strip() for n in next(csv.reader([header]))]
    missing = [c for c in columns if c not in names]
    if missing:
        raise RoughtracError(f"{what} {p}: line {header_line}: missing column(s) {', '.join(missing)} "
                             f"(the header must name {','.join(columns)})")
    index = [names.index(c) for c in columns]
    rows = lines[1:]
    if len(rows) > MAX_ROWS:
        raise RoughtracError(f"{what} {p}: more than {MAX_ROWS} rows")
    out = np.empty((len(rows), len(columns)))
    for r, (number, line) in enumerate(rows):
        cells = next(csv.reader([line]))
        if len(cells) != len(names):
            raise RoughtracError(f"{what} {p}: line {number}: {len(cells)} values, the header names {len(names)}")
        for j, i in enumerate(index):
            try:
                value = float(cells[i])
            except ValueError:
                raise RoughtracError(f"{what} {p}: line {number}: {columns[j]} is not a number: {cells[i].strip()!r}") from None
            if not math.isfinite(value):
                raise RoughtracError(f"{what} {p}: line {number}: {columns[j]} is not finite")
            out[r, j] = value
    if not rows:
        raise RoughtracError(f"{what} {p}: no data rows after the header")
    return {c: out[:, j] for j, c in enumerate(columns)}
