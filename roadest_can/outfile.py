"""Output files that never destroy data: checked before anything runs, written atomically.

:func:`check_outputs` refuses, before a command reads anything, an output that is one of its
inputs (the same file by device and inode, so a symlink or hard link to the input counts), two
outputs on one file, an output that is a directory, and an output in a directory that does not
exist or cannot be written. :class:`AtomicFile` writes to a temporary file in the target's
directory and renames it onto the target only when the writer finished (``commit``): an
interrupted or failed run leaves the previous file, if any, as it was and no half file under
the final name. A target that exists and is not a regular file (``/dev/null``, a FIFO) is
written directly: renaming onto it would replace the device node; a FIFO that no process reads
is refused (opening it would wait for ever). ``-`` is the standard output.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from roadest_can.errors import UsageError

#: (option or label, path); a path of None is an option not given
Named = tuple[str, "str | os.PathLike[str] | None"]

#: the output path that means the standard output
STDOUT = "-"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _is_special(path: Path) -> bool:
    """True when ``path`` exists and is not a regular file (a device or a FIFO)."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): compare where they would be
        try:
            return a.resolve() == b.resolve()
        except (OSError, RuntimeError):  # a symlink loop (check_output names it)
            return os.path.abspath(a) == os.path.abspath(b)


def check_output(option: str, path: Path) -> None:
    """UsageError unless ``path`` can be written as the output of ``option``."""
    if str(path) == STDOUT:
        return
    try:
        os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise UsageError(option, f"{path}: {exc.strerror} (a symlink loop)") from None
    if path.is_dir():
        raise UsageError(option, f"{path} is a directory; give a file name")
    if _is_special(path):
        return  # /dev/null and friends: written directly
    parent = path.parent
    if not parent.exists():
        raise UsageError(option, f"{path}: directory {parent} does not exist")
    if not parent.is_dir():
        raise UsageError(option, f"{path}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(option, f"{path}: cannot write in directory {parent} (permission denied)")
    try:  # root passes os.access everywhere: a read-only mount or /proc shows only on creation
        with tempfile.TemporaryFile(dir=parent, prefix=f".{path.name}.check-"):
            pass
    except OSError as exc:
        raise UsageError(
            option, f"{path}: cannot write in directory {parent} ({exc.strerror})"
        ) from None
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(option, f"{path} exists and is read-only")


def check_outputs(outputs: Sequence[Named], inputs: Sequence[Named] = ()) -> None:
    """Check every given output (:func:`check_output`), that none is an input and that no two
    outputs are the same file. Raises :class:`UsageError` naming the option."""
    given_inputs = [(label, Path(p)) for label, p in inputs if p is not None]
    seen: list[tuple[str, Path]] = []
    for option, raw in outputs:
        if raw is None:
            continue
        path = Path(raw)
        if str(path) == STDOUT:
            if any(str(earlier) == STDOUT for _, earlier in seen):
                other = next(o for o, earlier in seen if str(earlier) == STDOUT)
                raise UsageError(option, f"- is also {other}: give two different outputs")
            seen.append((option, path))
            continue
        special = _is_special(path)
        for label, source in given_inputs:
            if source.exists() and _same_file(path, source):
                raise UsageError(
                    option, f"{path} is the input {label} {source}: writing it would destroy it"
                )
        for other, earlier in seen:
            if not special and str(earlier) != STDOUT and _same_file(path, earlier):
                raise UsageError(option, f"{path} is also {other}: give two different files")
        check_output(option, path)
        seen.append((option, path))


def _open_special(path: Path) -> int:
    """A descriptor of the device or FIFO ``path`` open for writing. A FIFO is opened without
    waiting: with no process reading it, that fails (ENXIO) and is a UsageError naming it."""
    fifo = stat.S_ISFIFO(path.stat().st_mode)
    try:
        fd = os.open(path, os.O_WRONLY | (os.O_NONBLOCK if fifo else 0))
    except OSError as exc:
        if fifo and exc.errno == errno.ENXIO:
            problem = "a FIFO that no process reads (start its reader first)"
            raise UsageError(str(path), problem) from None
        raise
    if fifo:  # from here on a write waits for the reader, as to any pipe
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    return fd


class AtomicFile:
    """A text file written under a temporary name and renamed onto ``path`` by :meth:`commit`.

    As a context manager it commits when the block ends normally and discards on an exception.
    ``file`` is the open text stream; the file gets the mode ``open()`` would give it.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        encoding: str = "utf-8",
        newline: str | None = None,
        buffering: int = -1,
    ) -> None:
        self.path = Path(path)
        self._tmp: Path | None = None
        if str(self.path) == STDOUT or _is_special(self.path):
            fd = os.dup(1) if str(self.path) == STDOUT else _open_special(self.path)
            self.file: IO[str] = os.fdopen(
                fd, "w", encoding=encoding, newline=newline, buffering=buffering
            )
            return
        fd, name = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent
        )
        self._tmp = Path(name)
        try:
            os.fchmod(fd, 0o666 & ~_umask())
            self.file = os.fdopen(fd, "w", encoding=encoding, newline=newline, buffering=buffering)
        except BaseException:
            os.close(fd)
            self._tmp.unlink(missing_ok=True)
            raise

    def commit(self) -> None:
        """Close and move the finished file onto ``path`` (atomically, on one file system)."""
        self.file.close()
        if self._tmp is not None:
            os.replace(self._tmp, self.path)
            self._tmp = None

    def discard(self) -> None:
        """Close and remove the temporary file; ``path`` stays as it was."""
        self.file.close()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
            self._tmp = None

    def __enter__(self) -> AtomicFile:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
