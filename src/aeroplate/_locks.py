"""One writer at a time: an advisory lock on a file, released when its process ends."""

from __future__ import annotations

import contextlib
import errno
import os
import socket
from pathlib import Path

from .errors import CaseError

_WINDOWS_LOCK_OFFSET = 1 << 20  # the byte locked on Windows, beyond the text written


def _lock_nowait(fd: int) -> None:
    """Exclusive non-blocking lock on ``fd``; OSError if another process holds it."""
    try:
        import fcntl
    except ImportError:  # Windows: lock one byte past the holder's text, which stays readable
        import msvcrt
        os.lseek(fd, _WINDOWS_LOCK_OFFSET, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        return
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


# what the lock file needs, by the error that opening it gave
_LOCK_HINTS = {errno.EACCES: "its directory must be writable",
               errno.EPERM: "its directory must be writable",
               errno.EROFS: "its directory must be writable (the file system is read-only)",
               errno.ENOENT: "its directory must exist",
               errno.EISDIR: "it must be a file: remove that folder",
               errno.ENOTDIR: "a part of its path is not a folder"}


@contextlib.contextmanager
def exclusive_lock(lock: str | Path, cannot: str, busy: str):
    """Hold an advisory lock (``flock``; ``msvcrt.locking`` on Windows) on the file ``lock``
    while the block runs, taken without waiting.

    ``cannot`` starts the CaseError when the file cannot be opened; ``busy`` is the
    CaseError when another process holds the lock, its last ``{holder}`` replaced by the
    pid and host that process wrote into the file (replaced, not ``str.format``: the texts
    hold paths, and a path may hold braces).  The operating system releases the lock when its
    process ends in any way (SIGKILL included), so a killed run never leaves a stale lock.
    The file stays (removing it would race with a run opening it); the lock works between
    the processes of one host.
    """
    lock = Path(lock)
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        hint = _LOCK_HINTS.get(exc.errno, "it must be a file that can be opened for writing")
        if exc.errno in (errno.EACCES, errno.EPERM) and lock.is_file():
            hint = "the lock file exists: it must be writable"  # its folder need not be
        raise CaseError(f"{cannot}: {exc.strerror} ({str(lock)!r}); {hint}") from None
    try:
        try:
            _lock_nowait(fd)
        except OSError:
            try:
                os.lseek(fd, 0, os.SEEK_SET)
                holder = os.read(fd, 200).decode(errors="replace").strip()
            except OSError:
                holder = ""
            head, mark, tail = busy.rpartition("{holder}")  # the last: after any path
            raise CaseError(head + (holder or "process unknown") + tail if mark else busy
                            ) from None
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}".encode())
        yield
    finally:
        os.close(fd)  # releases the lock
