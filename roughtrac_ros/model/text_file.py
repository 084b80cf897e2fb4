"""Small text files users give us (tyre files, vehicle files, CSV tables of tests): read with a
size bound, each fault one line naming the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import RoughtracError


def read_text(path: str | Path, what: str, max_bytes: int, encoding: str = "utf-8") -> str:
    """The text of the ``what`` file at ``path``, refused if larger than ``max_bytes``."""
    p = Path(path)
    try:
        if p.stat().st_size > max_bytes:
            limit = f"{max_bytes >> 20} MiB" if max_bytes >= 1 << 20 else f"{max_bytes >> 10} KiB"
            raise RoughtracError(f"{what} {p}: larger than {limit}, not a {what}")
        return p.read_text(encoding=encoding)
    except FileNotFoundError:
        raise RoughtracError(f"{what} {p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RoughtracError(f"{what} {p}: cannot be read ({exc.__class__.__name__})") from None


def read_yaml(path: str | Path, what: str, max_bytes: int) -> Any:
    """The YAML document of the ``what`` file at ``path`` (not yet checked against any schema)."""
    import yaml

    text = read_text(path, what, max_bytes)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise RoughtracError(f"{what} {Path(path)}: not valid YAML{where}") from None
