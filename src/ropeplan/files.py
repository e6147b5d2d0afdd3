"""Files written whole, in the place they name, and read within a size limit.

Every file ropeplan writes (records, reports, plots, documents, videos, caches) goes through :func:`write_atomic` or
:func:`atomic_path`: the bytes go to a temporary file in the target's own directory, which is then renamed onto the
target. A reader sees the old file or the new one, never a part; a full disk leaves the old file as it was. A
symbolic link in a file's place is replaced by the file, never written through, unless the link is what the user
named (``follow=True``, for ``--out`` and ``--into``): then the file it points to is replaced, in its own directory.

Every file ropeplan reads from a user or a result directory goes through :func:`read_bounded`: at most ``limit``
bytes are read, so that ``/dev/zero``, a FIFO or a huge file is an error that names it, not a hung or exhausted
process.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

MiB = 1 << 20


class FileTooLarge(ValueError):
    """A file larger than its reader's limit (or an endless device); the message names the file and the limit."""


def _real_target(path: Path, follow: bool) -> Path:
    """The file a write replaces: ``path`` itself, or with ``follow`` the file its symbolic links lead to."""
    return Path(os.path.realpath(path)) if follow else path


def _mode_for(target: Path) -> int:
    """The permissions of the file being replaced, or a new file's (0o666 less the umask)."""
    try:
        st = os.stat(target, follow_symlinks=False)
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _temporary(target: Path, *, keep_suffix: bool = False) -> tuple[int, Path]:
    """A new temporary file beside ``target`` (``<name>.<pid>.<random>.tmp``, with ``keep_suffix`` ending in the
    target's suffix as well, for writers that choose a format by it)."""
    suffix = ".tmp" + (target.suffix if keep_suffix else "")
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f"{target.name}.{os.getpid()}.", suffix=suffix)
    return fd, Path(name)


def write_atomic(path: str | os.PathLike[str], data: str | bytes, *, follow: bool = False) -> Path:
    """Write ``data`` to ``path`` whole or not at all (see the module's text); returns the file written.

    ``follow``: ``path`` is the user's own name for the file, so a symbolic link there is followed (its target is
    replaced); otherwise a link in the file's place is itself replaced.

    Raises:
        OSError: when the file cannot be written (the disk is full, the directory is gone); the old file, if any, is
            then unchanged and no temporary file is left.
    """
    target = _real_target(Path(path), follow)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    mode = _mode_for(target)
    fd, tmp = _temporary(target)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(payload)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, follow: bool = False) -> Iterator[Path]:
    """A temporary path beside ``path`` (with its suffix) for a writer that takes a file name (matplotlib, Pillow,
    FFmpeg); when the block ends without an error the file is renamed onto ``path``, else removed.

    Raises:
        OSError: as :func:`write_atomic`; also for an empty file, which no writer means to leave.
    """
    target = _real_target(Path(path), follow)
    mode = _mode_for(target)
    fd, tmp = _temporary(target, keep_suffix=True)
    os.close(fd)
    try:
        yield tmp
        if tmp.stat().st_size == 0:
            raise OSError(f"nothing was written to {path}")
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def read_bounded(path: str | os.PathLike[str], *, limit: int, what: str, regular: bool = False) -> bytes:
    """The bytes of the file at ``path``, at most ``limit`` of them.

    ``what`` names the file's role in messages (``"--input"``, ``"a trial record"``). With ``regular``, only a
    regular file is read (a result directory's files: a FIFO or a device there is refused without opening it for
    long); otherwise a pipe or a device is read up to the limit.

    Raises:
        FileTooLarge: naming the file and the limit, for more than ``limit`` bytes.
        OSError: when the file cannot be opened or read, or (with ``regular``) is not a regular file.
    """
    flags = os.O_RDONLY | (os.O_NONBLOCK if regular else 0)
    fd = os.open(path, flags)
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode) or (regular and not stat.S_ISREG(st.st_mode)):
            raise OSError(f"{path} is not a regular file")
        if stat.S_ISREG(st.st_mode) and st.st_size > limit:
            raise FileTooLarge(f"{what}: {path} has {st.st_size} bytes, more than the limit of {_size(limit)}")
    except BaseException:
        os.close(fd)
        raise
    with os.fdopen(fd, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise FileTooLarge(f"{what}: {path} holds more than the limit of {_size(limit)}")
    return data


def _size(n: int) -> str:
    return f"{n // MiB} MiB" if n >= MiB and n % MiB == 0 else f"{n} bytes"


def inside(path: str | os.PathLike[str], root: str | os.PathLike[str]) -> bool:
    """Whether ``path``, its symbolic links followed, lies within the directory ``root`` (its links followed)."""
    real, base = os.path.realpath(path), os.path.realpath(root)
    return real == base or real.startswith(base.rstrip(os.sep) + os.sep)


__all__ = ["FileTooLarge", "MiB", "atomic_path", "inside", "read_bounded", "write_atomic"]
