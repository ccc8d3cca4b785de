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
import tempfile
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


def load(kind: str, key: str, fields: tuple[str, ...] | None = None,
         ) -> dict[str, np.ndarray] | None:
    """The stored arrays of an entry, or None if absent or unreadable.

    ``fields`` reads only those arrays (the others stay on disk: an ``.npz`` is read
    member by member); None if one of them is not in the entry.
    """
    root = cache_dir()
    if root is None:
        return None
    path = root / f"{entry_key(kind, key)}.npz"
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            names = data.files if fields is None else fields
            if not set(names) <= set(data.files):
                return None
            return {k: data[k] for k in names}
    except (OSError, ValueError):
        return None


def store(kind: str, key: str, arrays: dict[str, np.ndarray]) -> Path | None:
    """Write an entry atomically; returns its path (None when caching is off or fails)."""
    root = cache_dir()
    if root is None:
        return None
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=root, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        final = root / f"{entry_key(kind, key)}.npz"
        os.replace(tmp, final)
        return final
    except OSError:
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
