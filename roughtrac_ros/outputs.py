"""Output paths that never destroy what is not ours (no ROS, no numpy).

Every output (a bag, a report, a sweep's CSV and PNG, a tyre file, a keystore) is built under a
fresh hidden name beside its final place and moved there only when complete. The rules:

* the target must name a file or folder: not '.', '..', '/', nor an existing directory that is
  not an output of the same kind;
* a symbolic link at the target is refused (writing through it would land elsewhere);
* an existing target is replaced only with ``overwrite`` and only when it is recognisably an
  earlier output of the same kind (``looks_ours``);
* the staging name is unique (``mkdtemp``/``mkstemp``), so a stale or planted
  ``.NAME.partial`` is never used, followed or deleted;
* the final move never replaces a target that appeared meanwhile: without ``overwrite`` a file
  is hard-linked into place and a folder renamed with RENAME_NOREPLACE.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable

from .model.errors import RoughtracError

AT_FDCWD = -100
RENAME_NOREPLACE = 1


class OutputError(RoughtracError):
    """An output path that cannot be used; the message names it and why."""


def _libc_renameat2() -> Callable[[bytes, bytes], int] | None:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int

    def call(src: bytes, dst: bytes) -> int:
        return int(fn(AT_FDCWD, src, AT_FDCWD, dst, RENAME_NOREPLACE))

    return call


_RENAMEAT2 = _libc_renameat2()


def rename_no_replace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst``; FileExistsError if ``dst`` exists, never replacing it."""
    if src.is_file() and not src.is_symlink():
        os.link(src, dst)  # fails atomically if dst exists
        os.unlink(src)
        return
    if _RENAMEAT2 is not None:
        if _RENAMEAT2(os.fsencode(src), os.fsencode(dst)) == 0:
            return
        err = ctypes.get_errno()
        if err == errno.EEXIST or err == errno.ENOTEMPTY:
            raise FileExistsError(err, os.strerror(err), str(dst))
        if err not in (errno.ENOSYS, errno.EINVAL):
            raise OSError(err, os.strerror(err), str(dst))
    # No renameat2 (another OS or file system): the check and the rename are not one step.
    if os.path.lexists(dst):
        raise FileExistsError(errno.EEXIST, "File exists", str(dst))
    os.rename(src, dst)


def checked_target(path: str | Path, what: str, overwrite: bool, looks_ours: Callable[[Path], bool]) -> Path:
    """The output path ``path`` for a ``what`` (e.g. 'bag'), or OutputError naming why not."""
    raw = str(path)
    target = Path(raw)
    if raw.strip() == "" or target.name in ("", ".", "..") or raw.endswith(("/.", "/..")):
        raise OutputError(f"output {raw!r} names no {what}: give a file or folder name")
    if target.is_symlink():
        raise OutputError(f"output {raw} is a symbolic link: refusing to write through it; remove it or choose another name")
    if target.exists():
        if not overwrite:
            raise OutputError(f"output {raw} exists; remove it or pass --overwrite")
        if not looks_ours(target):
            raise OutputError(f"output {raw} exists and is not a {what} roughtrac wrote: refusing to replace it, even with --overwrite")
    parent = target.parent
    if parent.exists() and not parent.is_dir():
        raise OutputError(f"output {raw}: {parent} is not a directory")
    return target


class Staged:
    """A file or folder built under a unique hidden name beside ``target`` and committed at the end."""

    def __init__(self, target: Path, what: str, overwrite: bool, looks_ours: Callable[[Path], bool], folder: bool) -> None:
        self.target, self.what, self.overwrite, self.looks_ours = target, what, overwrite, looks_ours
        target.parent.mkdir(parents=True, exist_ok=True)
        prefix = f".{target.name}."
        if folder:
            self.path = Path(tempfile.mkdtemp(prefix=prefix, suffix=".partial", dir=target.parent))
        else:
            fd, name = tempfile.mkstemp(prefix=prefix, suffix=".partial", dir=target.parent)
            os.close(fd)
            self.path = Path(name)
        self.done = False

    def commit(self, built: Path | None = None) -> Path:
        """Move ``built`` (default: the staging path itself) to the target; the staging is removed."""
        source = built or self.path
        try:
            if self.overwrite and os.path.lexists(self.target):
                self._replace(source)
            else:
                try:
                    rename_no_replace(source, self.target)
                except FileExistsError:
                    raise OutputError(f"output {self.target} appeared while roughtrac was writing it (another run?): "
                                      "left it as it is and discarded this result") from None
        finally:
            self.discard()
        self.done = True
        return self.target

    def _replace(self, source: Path) -> None:
        if self.target.is_symlink() or not self.looks_ours(self.target):
            raise OutputError(f"output {self.target} changed while roughtrac was writing it and is no longer a {self.what} "
                              "roughtrac wrote: left it as it is and discarded this result")
        if source.is_dir():
            # Move the old one aside first: a rename onto a directory would not replace it whole.
            trash = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".old", dir=self.target.parent))
            old = trash / "old"
            os.rename(self.target, old)
            try:
                rename_no_replace(source, self.target)
            except OSError:
                os.rename(old, self.target)
                shutil.rmtree(trash, ignore_errors=True)
                raise
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.replace(source, self.target)

    def discard(self) -> None:
        """Remove the staging (only ever our own unique name)."""
        if self.path.is_dir() and not self.path.is_symlink():
            shutil.rmtree(self.path, ignore_errors=True)
        elif os.path.lexists(self.path):
            os.unlink(self.path)


def write_text(path: str | Path, text: str, what: str, overwrite: bool, looks_ours: Callable[[Path], bool]) -> Path:
    """Write ``text`` to ``path`` atomically under the rules above."""
    target = checked_target(path, what, overwrite, looks_ours)
    staged = Staged(target, what, overwrite, looks_ours, folder=False)
    try:
        staged.path.write_text(text, encoding="utf-8")
    except BaseException:
        staged.discard()
        raise
    return staged.commit()


def file_starts_with(*markers: bytes) -> Callable[[Path], bool]:
    """``looks_ours`` for files: a regular file whose first bytes hold one of ``markers``."""

    def check(path: Path) -> bool:
        if not path.is_file():
            return False
        with path.open("rb") as handle:
            head = handle.read(4096)
        return any(m in head for m in markers)

    return check
