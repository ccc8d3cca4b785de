"""Disk cache for expensive derived data (modes, coefficients, influence matrices).

Entries are ``.npz`` files of plain arrays (no pickles) in the user cache
directory, keyed by a hash of everything they depend on, the package version and
a fingerprint of the package's source (so an entry built by other code, even of
the same version number, is never read: a model from the cache is the model this
code builds, bit for bit).  The directory is ``$AEROPLATE_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/aeroplate`` or ``~/.cache/aeroplate``.  Setting
``AEROPLATE_CACHE_DIR=off`` disables the cache.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import numpy as np

from ._version import __version__
from .runtime import blas_limit


def cache_dir() -> Path | None:
    """The cache directory, or None when caching is off."""
    env = os.environ.get("AEROPLATE_CACHE_DIR")
    if env == "off":
        return None
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(base) / "aeroplate"


@functools.lru_cache(maxsize=1)
def source_fingerprint() -> str:
    """A hash of the package's Python sources (their paths and bytes), computed once."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def entry_key(kind: str, key: str) -> str:
    """File stem for an entry: its kind and a hash of its key, the package version and
    :func:`source_fingerprint`."""
    digest = hashlib.sha256(f"{kind}|{key}|{__version__}|{source_fingerprint()}"
                            .encode()).hexdigest()[:24]
    return f"{kind}-{digest}"


#: Members of an entry that are not arrays of the model: the checksums of the others.
CHECK_NAMES, CHECK_DIGESTS = "__fields__", "__digests__"
_WARNED: set[str] = set()


def _digest(a: np.ndarray) -> bytes:
    """A checksum of an array's content, dtype and shape (BLAKE2b, 16 bytes)."""
    h = hashlib.blake2b(digest_size=16)
    h.update(f"{a.dtype.str}|{a.shape}|".encode())
    h.update(np.ascontiguousarray(a).tobytes())
    return h.digest()


def _warn(key: str, message: str) -> None:
    """One warning per key and process."""
    if key not in _WARNED:
        import warnings
        from .errors import AeroplateWarning
        _WARNED.add(key)
        warnings.warn(message, AeroplateWarning, stacklevel=3)


def load(kind: str, key: str, fields: tuple[str, ...] | None = None,
         ) -> dict[str, np.ndarray] | None:
    """The stored arrays of an entry, or None if absent, damaged or unreadable.

    ``fields`` reads only those arrays (the others stay on disk: an ``.npz`` is read
    member by member); None if one of them is not in the entry.  Every array read is
    checked against the checksum stored with it: a damaged entry (truncated, bytes
    changed, not a zip file) is removed with one warning, and the caller rebuilds it.
    """
    root = cache_dir()
    if root is None:
        return None
    path = root / f"{entry_key(kind, key)}.npz"
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            stored = [str(n) for n in data[CHECK_NAMES]]
            digests = dict(zip(stored, data[CHECK_DIGESTS]))
            names = stored if fields is None else list(fields)
            if not set(names) <= set(stored):
                return None
            out = {k: data[k] for k in names}
        bad = [k for k in names if _digest(out[k]) != bytes(digests[k])]
        if bad:
            raise ValueError(f"checksum mismatch in {', '.join(bad)}")
        return out
    except Exception as exc:  # noqa: BLE001 - any failure to read is a damaged entry
        reason = f"{type(exc).__name__}: {exc}"
        _warn(str(path), f"the cache entry {str(path)!r} is damaged ({reason}); it is removed "
                         f"and rebuilt")
        try:
            path.unlink()
        except OSError:
            pass
        return None


def store(kind: str, key: str, arrays: dict[str, np.ndarray]) -> Path | None:
    """Write an entry atomically, with a checksum of each array; returns its path (None
    when caching is off or the entry cannot be written: one warning, and the run goes on
    with what it computed)."""
    from .errors import StorageError
    from .storage import write_atomically
    root = cache_dir()
    if root is None:
        return None
    names = sorted(arrays)
    members = {k: np.asarray(arrays[k]) for k in names}
    members[CHECK_NAMES] = np.array(names)
    members[CHECK_DIGESTS] = np.array([np.frombuffer(_digest(members[k]), np.uint8)
                                       for k in names]).reshape(len(names), 16)
    final = root / f"{entry_key(kind, key)}.npz"
    try:
        root.mkdir(parents=True, exist_ok=True)
        return write_atomically(final, lambda tmp: np.savez(tmp, **members))
    except (StorageError, OSError) as exc:
        _warn(f"store:{root}", f"cannot write the cache in {str(root)!r} ({exc}); the run goes "
                               f"on without it (set AEROPLATE_CACHE_DIR to another folder, or "
                               f"'off')")
        return None


def cached_arrays(kind: str, key: str, compute, use_cache: bool = True) -> dict[str, np.ndarray]:
    """The arrays of an entry: loaded when stored, else ``compute()`` and stored.

    Safe under concurrent runs: two processes computing the same entry both
    write complete files under temporary names and rename them into place, so
    a reader sees one complete entry or none.
    """
    if use_cache:
        stored = load(kind, key)
        if stored is not None:
            return stored
    with blas_limit():  # the package's threading policy, however the entry is reached
        arrays = compute()
    if use_cache:
        store(kind, key, arrays)
    return arrays
