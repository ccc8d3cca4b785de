"""Disk cache for expensive derived data (modes, coefficients, influence matrices).

Entries are ``.npz`` files of plain arrays (no pickles) in the user cache
directory, keyed by a hash of everything they depend on, the package version and
a fingerprint of the package's source (so an entry built by other code, even of
the same version number, is never read: a model from the cache is the model this
code builds, bit for bit).  The directory is ``$AEROPLATE_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/aeroplate`` or ``~/.cache/aeroplate``.  Setting
``AEROPLATE_CACHE_DIR=off`` disables the cache.

Each entry also names the code that wrote it (:func:`code_stamp`), so that the entries
other versions or sources left behind, which this code never reads, can be told apart
and removed (:func:`contents`, :func:`clear`; ``aeroplate cache info`` and ``clear``).
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import time
from dataclasses import dataclass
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
#: Member naming the code that wrote an entry (:func:`code_stamp`).
SOURCE_NAME = "__source__"
_WARNED: set[str] = set()


def code_stamp() -> str:
    """"<version>|<source fingerprint>": the code whose entries this code reads."""
    return f"{__version__}|{source_fingerprint()}"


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
    except FileNotFoundError:  # removed meanwhile (aeroplate cache clear): a miss
        return None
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
    members[SOURCE_NAME] = np.array(code_stamp())
    final = root / f"{entry_key(kind, key)}.npz"
    try:
        root.mkdir(parents=True, exist_ok=True)
        path = write_atomically(final, lambda tmp: np.savez(tmp, **members))
    except (StorageError, OSError) as exc:
        _warn(f"store:{root}", f"cannot write the cache in {str(root)!r} ({exc}); the run goes "
                               f"on without it (set AEROPLATE_CACHE_DIR to another folder, or "
                               f"'off')")
        return None
    try:
        _hint_stale(root)
    except OSError:  # a folder that can be written but not listed: no hint, the run goes on
        pass
    return path


# ----------------------------------------------------------------------------- upkeep

#: stale entries beyond this many bytes bring a hint when an entry is stored
STALE_HINT_BYTES = 500 * 2**20
#: a temporary file of the atomic writer older than this (s) is a killed run's leftover
LEFTOVER_AGE_S = 3600.0


@dataclass(frozen=True)
class CacheContents:
    """What a cache directory holds.

    ``current_*``: entries this code reads (written by this version and these sources);
    ``stale_*``: entries it never reads (another version or other sources wrote them,
    or they open but cannot be read); ``leftover_*``: temporary files of runs killed
    while writing an entry, older than an hour.  Only the names the cache writes count
    (:data:`ENTRY_NAME`, :data:`TEMPORARY_NAME`): other files in the folder are not the
    cache's.  ``entries`` counts current and stale entries, ``bytes`` those and the
    leftovers.  Sizes in bytes; ``directory`` None when the cache is off."""

    directory: str | None
    current_entries: int = 0
    current_bytes: int = 0
    stale_entries: int = 0
    stale_bytes: int = 0
    leftover_files: int = 0
    leftover_bytes: int = 0

    @property
    def entries(self) -> int:
        return self.current_entries + self.stale_entries

    @property
    def bytes(self) -> int:
        return self.current_bytes + self.stale_bytes + self.leftover_bytes

    def to_dict(self) -> dict:
        return {"directory": self.directory, "entries": self.entries, "bytes": self.bytes,
                "current_entries": self.current_entries, "current_bytes": self.current_bytes,
                "stale_entries": self.stale_entries, "stale_bytes": self.stale_bytes,
                "leftover_files": self.leftover_files, "leftover_bytes": self.leftover_bytes}


#: the names the cache writes: entries (``<kind>-<24 hex digits>.npz``, :func:`entry_key`)
#: and the atomic writer's temporary files of them (``.<entry stem>.<random>.tmp.npz``);
#: any other file in the folder is not the cache's, and is neither counted nor removed
ENTRY_NAME = re.compile(r"^[A-Za-z0-9_.-]+-[0-9a-f]{24}\.npz$")
TEMPORARY_NAME = re.compile(r"^\.[A-Za-z0-9_.-]+-[0-9a-f]{24}\.[A-Za-z0-9_]+\.tmp\.npz$")


def written_by(path: str | Path) -> str | None:
    """The :func:`code_stamp` stored in an entry; "" for an entry that stores none (code
    before the stamp, which is other code than this) or that is damaged (not a zip file).
    Raises OSError when the file cannot be opened now (removed meanwhile, too many open
    files): whose it is, is then unknown."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return str(data[SOURCE_NAME]) if SOURCE_NAME in data.files else ""
    except OSError:
        raise
    except Exception:  # noqa: BLE001 - a file that opens but cannot be read is damaged
        return ""


def _classified(root: Path) -> dict[str, list[tuple[Path, int]]]:
    """The files of a cache directory by kind: current, stale, leftover (path, bytes)."""
    out: dict[str, list[tuple[Path, int]]] = {"current": [], "stale": [], "leftover": []}
    if not root.is_dir():
        return out
    stamp, now = code_stamp(), time.time()
    for path in sorted(root.iterdir()):
        entry, temporary = ENTRY_NAME.match(path.name), TEMPORARY_NAME.match(path.name)
        if not (entry or temporary):  # not a file the cache writes: not the cache's
            continue
        try:
            info = path.stat()
            if not path.is_file():
                continue
            if temporary:  # the atomic writer's temporary file
                if now - info.st_mtime > LEFTOVER_AGE_S:
                    out["leftover"].append((path, info.st_size))
                continue
            kind = "current" if written_by(path) == stamp else "stale"
        except OSError:  # removed meanwhile, or cannot be opened now: neither counted nor
            continue     # removed (a current entry must never be taken for a stale one)
        out[kind].append((path, info.st_size))
    return out


def _summary(root: Path | None, files: dict) -> CacheContents:
    if root is None:
        return CacheContents(None)
    n = {k: (len(v), sum(b for _, b in v)) for k, v in files.items()}
    return CacheContents(str(root), *n["current"], *n["stale"], *n["leftover"])


def contents() -> CacheContents:
    """What the cache directory holds (:class:`CacheContents`)."""
    root = cache_dir()
    return _summary(root, _classified(root) if root is not None else {})


def clear(stale_only: bool = False) -> tuple[CacheContents, CacheContents]:
    """Remove the cache's entries (with ``stale_only``, only those this code never reads)
    and the leftovers of killed runs: (what was removed, what remains).

    Safe beside running commands: an entry removed under a reader is read by it or
    missed (and rebuilt); a writer's temporary file younger than an hour is not touched.
    Raises StorageError (exit 74) naming a file that cannot be removed."""
    from .storage import storage_error
    root = cache_dir()
    if root is None:
        return CacheContents(None), CacheContents(None)
    files = _classified(root)
    removed = {k: ([] if (stale_only and k == "current") else v) for k, v in files.items()}
    for path, _ in (p for v in removed.values() for p in v):
        try:
            path.unlink(missing_ok=True)
        except OSError as exc:
            raise storage_error(exc, path, "remove") from None
    kept = {k: ([] if removed[k] else v) for k, v in files.items()}
    return _summary(root, removed), _summary(root, kept)


_HINTED: set[str] = set()


def _hint_stale(root: Path) -> None:
    """After a store: one warning per process and directory when the entries this code
    never reads pass STALE_HINT_BYTES, with the command that removes them."""
    if str(root) in _HINTED:
        return
    _HINTED.add(str(root))
    stale = _summary(root, _classified(root))
    if stale.stale_bytes + stale.leftover_bytes >= STALE_HINT_BYTES:
        _warn(f"stale:{root}", f"the cache in {str(root)!r} holds "
                               f"{(stale.stale_bytes + stale.leftover_bytes) / 2**30:.1f} GiB "
                               f"this version of the package never reads (entries of other "
                               f"versions or sources): 'aeroplate cache clear --stale' "
                               f"removes them")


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
