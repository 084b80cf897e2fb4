"""Small files users give us (tyre files, vehicle files, CSV tables of tests, parameter files,
a bag's metadata.yaml): read with a size bound, each fault one line naming the file.

Only regular files are read: a directory, FIFO, socket or device is refused by what it is (a
FIFO would block forever, /dev/zero would never end). The bound is on the bytes actually read,
not on what ``stat`` reports, since a file may claim size 0 and hold gigabytes. YAML documents
are refused past a nesting depth and a size with every alias expanded, the two ways a short
file becomes a huge or endlessly deep object.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import Any

from .errors import RoughtracError

YAML_MAX_DEPTH = 64
YAML_MAX_NODES = 200_000  # scalars and collections, aliases expanded: a bag's metadata.yaml of 1000 topics has 20 000


def _limit(max_bytes: int) -> str:
    return f"{max_bytes >> 20} MiB" if max_bytes >= 1 << 20 else f"{max_bytes >> 10} KiB"


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def printable(text: str, limit: int = 200) -> str:
    """``text`` without control and format characters (a terminal escape in a tyre's name would
    recolour or clear the user's screen when printed), at most ``limit`` characters."""
    import unicodedata

    clean = "".join(c for c in text if unicodedata.category(c) not in ("Cc", "Cf", "Cs", "Co"))
    return clean[:limit]


def check_regular(path: str | Path, what: str) -> Path:
    """``path`` if it is a regular file (through symbolic links), else one line saying what it is."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        if os.path.islink(p):
            raise RoughtracError(f"{what} {p}: a symbolic link to nothing") from None
        raise RoughtracError(f"{what} {p}: no such file") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise RoughtracError(f"{what} {p}: a loop of symbolic links") from None
        raise RoughtracError(f"{what} {p}: cannot be read ({exc.strerror or exc.__class__.__name__})") from None
    if not stat.S_ISREG(mode):
        raise RoughtracError(f"{what} {p}: {_kind(mode)}, not a file")
    return p


def read_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of the ``what`` file at ``path``, refused past ``max_bytes`` actually read."""
    p = check_regular(path, what)
    try:
        # O_NONBLOCK: a FIFO swapped in after the check must not block the open.
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                raise RoughtracError(f"{what} {p}: not a regular file")
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise RoughtracError(f"{what} {p}: cannot be read ({exc.strerror or exc.__class__.__name__})") from None
    if len(data) > max_bytes:
        raise RoughtracError(f"{what} {p}: larger than {_limit(max_bytes)}, not a {what}")
    return data


def read_text(path: str | Path, what: str, max_bytes: int, encoding: str = "utf-8") -> str:
    """The text of the ``what`` file at ``path``, refused if larger than ``max_bytes``."""
    data = read_bytes(path, what, max_bytes)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError:
        raise RoughtracError(f"{what} {Path(path)}: not {encoding.split('-')[0].upper()} text") from None


def parse_yaml(text: str, what: str, where: str | Path) -> Any:
    """The YAML document ``text`` of the ``what`` at ``where``, refused past the nesting and the
    expanded-size bounds, and with a key given twice in one mapping (YAML would keep the last
    silently), all checked on the parser's events, before anything is built."""
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    sizes: dict[str, int] = {}  # anchor → nodes of its subtree, expanded
    stack: list[list[Any]] = [[0, None]]  # per open collection: [nodes so far, its anchor]
    # per open collection: None for a sequence, else [its keys so far → their line, whether a key comes next]
    keys: list[list[Any] | None] = [None]
    try:
        for event in yaml.parse(text, Loader=loader):
            if isinstance(event, (yaml.ScalarEvent, yaml.AliasEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                mapping = keys[-1]
                if mapping is not None:
                    if mapping[1] and isinstance(event, yaml.ScalarEvent) and event.value != "<<":
                        line, first = (event.start_mark.line + 1 if event.start_mark else 0), mapping[0].get(event.value)
                        mapping[0][event.value] = line
                        if first is not None:
                            raise RoughtracError(f"{what} {where}: key {printable(event.value, 80)!r} at line {line} is given "
                                                 f"twice in one mapping (first at line {first}): YAML would keep only the last")
                    mapping[1] = not mapping[1]
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                stack.append([1, event.anchor])
                keys.append([{}, True] if isinstance(event, yaml.MappingStartEvent) else None)
                if len(stack) > YAML_MAX_DEPTH + 1:
                    raise RoughtracError(f"{what} {where}: nested deeper than {YAML_MAX_DEPTH} levels, not a {what}")
                continue
            if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                size, anchor = stack.pop()
                keys.pop()
            elif isinstance(event, yaml.ScalarEvent):
                size, anchor = 1, event.anchor
            elif isinstance(event, yaml.AliasEvent):
                size, anchor = sizes.get(event.anchor or "", 1), None
            else:
                continue
            if anchor is not None:
                sizes[anchor] = size
            stack[-1][0] += size
            if stack[0][0] + sum(level[0] for level in stack[1:]) > YAML_MAX_NODES:
                raise RoughtracError(f"{what} {where}: its aliases expand to more than {YAML_MAX_NODES} YAML nodes, not a {what}")
        return yaml.load(text, Loader=loader)
    except RoughtracError:
        raise
    except ValueError as exc:  # an integer of more digits than Python converts (sys.get_int_max_str_digits)
        raise RoughtracError(f"{what} {where}: a value cannot be read ({printable(str(exc), 80)})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise RoughtracError(f"{what} {where}: not valid YAML{at}") from None


def read_yaml(path: str | Path, what: str, max_bytes: int) -> Any:
    """The YAML document of the ``what`` file at ``path`` (not yet checked against any schema)."""
    return parse_yaml(read_text(path, what, max_bytes), what, Path(path))
