"""The one way the package writes a file: atomically, durably, and cleanly when the disk fails.

Every file the package writes (result files, figures, reports, case files, the disk
cache, measured campaigns, a sweep store's creation) goes through :func:`write_atomically`
(or :func:`write_directory` for a folder such as a zarr store):

1. a temporary name in the target's own folder (``.STEM.XXXXXXXX.tmp.SUFFIX``: the suffix
   kept, for writers that choose the format by it);
2. the content written there, flushed and synced to the disk;
3. renamed onto the target (atomic on one file system: a reader sees the old file, none, or
   the complete new one) and the folder synced;
4. on every failure (the disk full, no permission, Ctrl-C) the temporary file removed, and
   an ``OSError`` raised as :class:`~aeroplate.errors.StorageError`, naming the file.

A NetCDF file is made in memory and written as bytes (:func:`write_netcdf`), so that a disk
that fills up fails in this module's own write, not inside the HDF5 library, whose file
left half-closed had crashed the process at exit (a segmentation fault after the error
line, every time on a 300 kB tmpfs).
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Callable

from .errors import StorageError

__all__ = ["write_atomically", "write_bytes", "write_text", "write_netcdf", "write_figure",
           "write_directory", "atomic_temporaries", "storage_error"]


def storage_error(exc: OSError, path: str | Path, doing: str = "write") -> StorageError:
    """The :class:`StorageError` of an ``OSError`` met writing ``path``: the file, what the
    system said, and what to do about it."""
    if isinstance(exc, StorageError):
        return exc
    what = exc.strerror or str(exc)
    advice = {28: "free some space and run again",  # ENOSPC
              122: "free some space (the disk quota is used up) and run again",  # EDQUOT
              27: "the file is larger than this process may write (ulimit -f)",  # EFBIG
              13: "the folder must be writable", 1: "the folder must be writable",
              30: "the file system is read-only: choose another folder"}.get(exc.errno, "")
    text = f"cannot {doing} {str(path)!r}: {what}" + (f"; {advice}" if advice else "")
    err = StorageError(exc.errno, text)
    err.filename = str(path)
    return err


def _sync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable (where the platform lets a folder be synced)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomically(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, sync it, rename it onto
    ``path``; returns ``path``.

    Raises
    ------
    StorageError
        When the folder cannot take the file (the disk full, no permission): the temporary
        file is removed and ``path`` is as it was.
    """
    final = Path(path)
    folder = final.parent if str(final.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{final.stem}.",
                                   suffix=f".tmp{final.suffix}")
    except OSError as exc:
        raise storage_error(exc, final) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        with open(tmp_path, "rb+") as fh:  # the content on the disk before the rename
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp_path, final)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        raise storage_error(exc, final) from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    _sync_folder(folder)
    return final


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return write_atomically(path, write)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically, as UTF-8."""
    return write_bytes(path, text.encode("utf-8"))


def write_netcdf(path: str | Path, dataset) -> Path:
    """Write an xarray Dataset as NetCDF-4 (h5netcdf), made in memory first."""
    return write_bytes(path, bytes(dataset.to_netcdf(engine="h5netcdf")))


def write_figure(path: str | Path, fig, **savefig) -> Path:
    """Write a matplotlib figure (its format from ``savefig['format']``), made in memory."""
    import io
    buffer = io.BytesIO()
    fig.savefig(buffer, **savefig)
    return write_bytes(path, buffer.getvalue())


def write_directory(path: str | Path, build: Callable[[Path], object],
                    exists_error: Callable[[Path], Exception] | None = None) -> Path:
    """Call ``build(tmp)`` on a temporary folder beside ``path``, then rename it onto
    ``path`` (which must not exist); on failure the temporary folder is removed.

    ``exists_error(path)`` is the error raised when another run created ``path`` meanwhile
    (default: a StorageError).
    """
    final = Path(path)
    try:
        tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.", suffix=".tmp"))
    except OSError as exc:
        raise storage_error(exc, final, "create") from None
    try:
        build(tmp)
        try:
            os.rename(tmp, final)
        except OSError:
            if final.exists() and exists_error is not None:
                raise exists_error(final) from None
            raise
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise storage_error(exc, final, "create") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _sync_folder(final.parent)
    return final


def atomic_temporaries(path: str | Path) -> list[Path]:
    """The temporary files :func:`write_atomically` left beside ``path`` (writes killed
    before their rename, which no ``finally`` removed): ``.STEM.XXXXXXXX.tmp.SUFFIX``,
    XXXXXXXX being the eight random characters of ``tempfile.mkstemp``.

    Only that exact form: a user's file such as ``.F2.notes.tmp.txt`` beside ``F2.png``
    is not one.
    """
    final = Path(path)
    folder = final.parent if str(final.parent) else Path(".")
    form = re.compile(rf"\.{re.escape(final.stem)}\.[a-z0-9_]{{8}}\.tmp"
                      rf"{re.escape(final.suffix)}")
    return [p for p in folder.glob(f".{final.stem}.*") if form.fullmatch(p.name)]
