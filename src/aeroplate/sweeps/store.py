"""The sweep store: a zarr group, one labelled variable per output over the sweep axes.

Layout (read with ``xarray.open_zarr(STORE)``):

- one dimension per sweep axis, in the spec's order, with its values as the
  coordinate (``U``, ``alpha0_deg``, ``modes.n_inplane``, ``variant``, ...), and
  the extra dimensions of vector outputs (``boundary``, ``frequency_hz``,
  ``lco_speed_m_s``);
- one float64 variable per output (NaN where not computed), with ``units``
  and ``long_name`` attributes;
- ``status`` (int8): 0 pending, 1 done, 2 failed; ``error`` (string): the
  message of a failed point ("" otherwise; a done point may carry a note);
- a spec of several ``[studies]`` makes one such group per study under a root
  group whose attributes hold the spec (``xarray.open_zarr(STORE, group=NAME)``,
  or all at once ``xarray.open_datatree(STORE, engine="zarr")``);
- attributes: ``spec_toml`` (the SPEC text), ``case_toml`` (the base case),
  ``variants_toml`` (JSON {name: case TOML}, when there are variants),
  ``analysis``, ``settings_json``, ``sweep_key`` (a hash of the parsed spec:
  a store resumes only with the same sweep), ``package_version``.

Every variable is chunked in blocks of neighbouring points (at most
``CHUNK_VALUES`` values a chunk, whole trailing axes first): one chunk a point
made a store of 20 000 points take 30 s to create and 3 s a variable to read
(one file each), and a million-point store would have been unusable.  The run
holds the points that come back and writes them together (:class:`PointWriter`):
each chunk they fall in is read and written once (one run writes a store at a
time, under the writer lock).  zarr's local store writes each chunk to a
temporary file and renames it into place, so a chunk is either its old or its
new content, never a torn write.  The points of a write go outputs first,
``error`` next and ``status`` last: a process killed at any moment leaves every
point either marked done with all its outputs, or not marked done (and
recomputed on resume, to the same values).  The store itself
is created in a temporary directory beside its path and renamed into place,
so a store that exists is complete.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import warnings
from pathlib import Path

import numpy as np

from .._locks import exclusive_lock
from .._version import __version__
from ..errors import CaseError
from ..storage import write_directory
from .analyses import STATUS_PENDING
from .spec import StudySet, SweepSpec, axis_coordinate

FORMAT = 1
EXTRA_UNITS = {"frequency_hz": "Hz", "lco_speed_m_s": "m/s"}  # of the vector outputs' dims
CHUNK_VALUES = 4096  # values per chunk of a variable (32 kB of float64)


def block_chunks(shape: tuple[int, ...], max_values: int = CHUNK_VALUES) -> tuple[int, ...]:
    """Chunk shape of a variable: whole trailing axes while they fit in ``max_values``
    values, then as many rows of the next axis as fit, and 1 along the axes before it.

    >>> block_chunks((199, 101))
    (40, 101)
    >>> block_chunks((3, 4, 57))
    (3, 4, 57)
    >>> block_chunks((5000,))
    (4096,)
    """
    chunks, room = [], max(1, int(max_values))
    for n in reversed(shape):
        take = max(1, min(int(n), room))
        chunks.append(take)
        room = max(1, room // take) if take == n else 1
    return tuple(reversed(chunks))


def sweep_key(spec: SweepSpec) -> str:
    """A hash of what determines the sweep's results (analysis, axes, case, settings)."""
    body = {"analysis": spec.analysis,
            "axes": [[a.name, a.kind, [repr(v) for v in a.values]] for a in spec.axes],
            "case": spec.case.to_toml(), "variants": [list(v) for v in spec.variants],
            "settings": [[k, repr(v)] for k, v in spec.settings], "format": FORMAT}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:24]


def _template(spec: SweepSpec):
    import xarray as xr
    st = spec.settings_dict()
    dims = tuple(a.name for a in spec.axes)
    shape = spec.shape
    extra = spec.kind.extra(st)
    coords = {a.name: (a.name, axis_coordinate(a), {"units": a.units} if a.units else {})
              for a in spec.axes}
    for d, values in extra.items():
        coords[d] = (d, np.asarray(values, dtype=float if d != "boundary" else np.int64),
                     {"units": EXTRA_UNITS[d]} if d in EXTRA_UNITS else {})
    data, encoding = {}, {}
    for out in spec.kind.outputs(st):
        odims = dims + ((out.dim,) if out.dim else ())
        oshape = shape + ((len(extra[out.dim]),) if out.dim else ())
        data[out.name] = (odims, np.full(oshape, np.nan),
                          {"units": out.units, "long_name": out.long_name})
        encoding[out.name] = {"chunks": block_chunks(oshape)}
    data["status"] = (dims, np.full(shape, STATUS_PENDING, dtype=np.int8),
                      {"long_name": "0 pending, 1 done, 2 failed"})
    data["error"] = (dims, np.full(shape, "", dtype=object),
                     {"long_name": "error message of a failed point"})
    encoding["status"] = {"chunks": block_chunks(shape)}
    encoding["error"] = {"chunks": block_chunks(shape)}
    attrs = {"spec_toml": spec.text, "case_toml": spec.case.to_toml(),
             "analysis": spec.analysis, "settings_json": json.dumps(st, sort_keys=True),
             "sweep_key": sweep_key(spec), "package_version": __version__,
             "sweep_format": FORMAT, "n_points": spec.n_points}
    if spec.variants:
        attrs["variants_toml"] = json.dumps(dict(spec.variants))
    return xr.Dataset(data, coords=coords, attrs=attrs), encoding


def _created_meanwhile(final: Path) -> CaseError:
    """The error of a store another run created between our check and our rename."""
    return CaseError(f"--out {str(final)!r} was created by another run meanwhile; "
                     "resume it with --resume, or choose a new path")


def remove_stale_temporaries(path: str | Path) -> list[Path]:
    """Remove the temporary directories a killed run left while creating this store
    (``.NAME.*.tmp`` beside it).  Call it holding the writer lock: no live run is then
    creating this store, so every such directory is a dead run's.  Returns those removed."""
    final = Path(path)
    gone = []
    if final.parent.is_dir():
        for tmp in final.parent.glob(f".{final.name}.*.tmp"):
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
                gone.append(tmp)
    return gone


def create(path: str | Path, spec: SweepSpec) -> None:
    """Create the store of a sweep, every point pending (atomic: temporary dir + rename)."""
    ds, encoding = _template(spec)

    def build(tmp: Path) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zarr v3: consolidated metadata not in the spec
            ds.to_zarr(tmp, mode="w", encoding=encoding, consolidated=True, zarr_format=3)
    write_directory(path, build, _created_meanwhile)


def set_key(studies: StudySet) -> str:
    """A hash of the studies' names and sweep keys."""
    body = [[name, sweep_key(sp)] for name, sp in studies.studies]
    return hashlib.sha256(json.dumps(body).encode()).hexdigest()[:24]


def create_set(path: str | Path, studies: StudySet) -> None:
    """Create the store of a StudySet: a root group (the spec in its attributes) with one
    group per study, every point pending (atomic: temporary dir + rename)."""
    import zarr

    def build(tmp: Path) -> None:
        zarr.open_group(str(tmp), mode="w", zarr_format=3, attributes={
            "spec_toml": studies.text, "studies": [n for n, _ in studies.studies],
            "sweep_key": set_key(studies), "package_version": __version__,
            "sweep_format": FORMAT, "n_points": studies.n_points})
        for name, sp in studies.studies:
            create(tmp / name, sp)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zarr v3: consolidated metadata not in the spec
            zarr.consolidate_metadata(str(tmp))
    write_directory(path, build, _created_meanwhile)


LOCK_SUFFIX = ".lock"


def lock_path(path: str | Path) -> Path:
    """The writer lock of a store: the file STORE.lock beside it (inside the store, zarr would
    warn about an unknown object whenever the store is read without consolidated metadata).

    The path is resolved first, so runs that reach one store through different paths (a
    symbolic link, a relative path) take the same lock.
    """
    p = Path(path).resolve()
    return p.with_name(p.name + LOCK_SUFFIX)


@contextlib.contextmanager
def writer_lock(path: str | Path):
    """Hold the store's writer lock while the block runs: one run writes a store at a time.

    An advisory lock on :func:`lock_path` (:func:`aeroplate._locks.exclusive_lock`), taken
    without waiting: a second run on the same store gets a CaseError naming the process
    that holds it.  A killed run (SIGKILL included) releases it.  The lock works between
    the processes of one host (the client of a distributed sweep, which does all the
    writing, runs on one host).
    """
    with exclusive_lock(lock_path(path), f"cannot take the writer lock of store {str(path)!r}",
                        f"store {str(path)!r} is being written by another run ({{holder}}); "
                        "wait for it to end or stop it (a killed run releases the store), "
                        "then --resume"):
        yield


def check_path(path: str | Path, resume: bool) -> bool:
    """Whether the store exists; CaseError if it cannot be used as asked."""
    p = Path(path)
    if str(path) == "" or (p.exists() and not p.is_dir()):
        raise CaseError(f"--out must be a directory path for the zarr store; got {str(path)!r}")
    if p.exists():
        if not (p / "zarr.json").is_file():
            raise CaseError(f"--out {str(path)!r} exists and is not a sweep store; choose a new "
                            f"path")
        if not resume:
            raise CaseError(f"--out {str(path)!r} exists; pass --resume (resume=True) to "
                            f"complete it, or choose a new path")
        return True
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise CaseError(f"--out {str(path)!r}: its parent directory {str(parent)!r} must exist "
                        f"and be writable")
    # a new store inside a store (zarr would read it as a group of that one): name the
    # outermost (its arrays and groups hold a zarr.json too)
    stores = [f for f in (parent.resolve(), *parent.resolve().parents) if (f / "zarr.json")
              .is_file()]
    if stores:
        raise CaseError(f"--out {str(path)!r} is inside the zarr store {str(stores[-1])!r}; "
                        "choose a path outside it")
    return False


def open_group(path: str | Path, spec: SweepSpec | StudySet | None = None):
    """The store's zarr group, for writing; with ``spec``, checks it is that sweep's store."""
    import zarr
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zarr's warnings of a foreign store: refused below
            g = zarr.open_group(str(path), mode="r+")
            if "sweep_format" not in g.attrs:
                raise ValueError("no sweep_format attribute")
            if "studies" not in g.attrs and ("status" not in g or "error" not in g):
                raise ValueError("no status or error array")  # (a [studies] root has none)
    except (ValueError, KeyError, TypeError, OSError) as exc:  # corrupt JSON, a foreign store
        reason = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise CaseError(f"store {str(path)!r} is not a readable sweep store ({reason}); "
                        "give the folder of a store aeroplate sweep made, or a new --out") \
            from None
    if spec is not None:
        key = g.attrs.get("sweep_key")
        want = set_key(spec) if isinstance(spec, StudySet) else sweep_key(spec)
        if key != want:
            raise CaseError(f"store {str(path)!r} was made by another sweep (sweep_key "
                            f"{key!r}, this spec {want!r}{_what_differs(g, spec)}); "
                            "resume it with the spec that made it, or choose a new --out")
        made_by = g.attrs.get("package_version")
        if made_by != __version__:  # a resumed store holds the results of one version
            raise CaseError(f"store {str(path)!r} was written by aeroplate {made_by}; this is "
                            f"aeroplate {__version__}, whose points could differ: complete it "
                            f"with aeroplate {made_by}, or run the spec to a new --out")
    return g


def _what_differs(group, spec) -> str:
    """Where a store's sweep and this spec part: [studies] in one and not the other, the
    spec text, or the base case (a case file edited since), with the first line that
    differs."""
    attrs = group.attrs
    held = attrs.get("studies")
    if (held is not None) != isinstance(spec, StudySet):
        return (f": the store holds the [studies] {', '.join(map(str, held))}, this spec has "
                "no [studies]" if held is not None else
                ": the store holds one sweep, this spec has [studies]")
    if isinstance(spec, StudySet):  # the base case is in each study's group
        pairs = [("the spec text", attrs.get("spec_toml", ""), spec.text)]
        name, sp = next(((n, sp) for n, sp in spec.studies if n in held), (None, None))
        try:
            case = group[name].attrs.get("case_toml", "") if name is not None else None
        except (KeyError, ValueError, OSError):
            case = None
        if case is not None:
            pairs.insert(0, ("the base case", case, sp.case.to_toml()))
    else:
        pairs = [("the base case", attrs.get("case_toml", ""), spec.case.to_toml()),
                 ("the spec text", attrs.get("spec_toml", ""), spec.text)]
    for what, old, new in pairs:
        if old != new:
            a, b = old.splitlines(), new.splitlines()
            k = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
            was = a[k].strip() if k < len(a) else "(nothing)"
            now = b[k].strip() if k < len(b) else "(nothing)"
            return f": {what} differs, line {k + 1}: {was!r} in the store, {now!r} now"
    return ""


def read_status(group) -> np.ndarray:
    """The status array (0 pending, 1 done, 2 failed)."""
    return np.asarray(group["status"][...])


#: Points a :class:`PointWriter` holds before it writes them (it writes sooner after
#: ``FLUSH_SECONDS``): one zarr read and write per chunk touched and variable, instead of
#: one read-modify-write per point and variable (13-17 ms a point, nine variables).
BLOCK_POINTS = 256
FLUSH_SECONDS = 1.0


class PointWriter:
    """Points of one group, held and written chunk by chunk.

    Every flush writes the outputs of all its points, then their errors, then their
    statuses: a process killed at any moment leaves each point either done with all its
    outputs or not done (recomputed on resume), as :func:`write_point` does for one.
    What a killed run loses is at most the points held (``BLOCK_POINTS``, or
    ``FLUSH_SECONDS`` of results); ``flush`` writes them on every other ending.
    """

    def __init__(self, group, outputs, max_points: int = BLOCK_POINTS,
                 max_seconds: float = FLUSH_SECONDS):
        import time
        self.group, self.outputs = group, tuple(outputs)
        self.max_points, self.max_seconds = int(max_points), float(max_seconds)
        self._held: list = []
        self._clock = time.monotonic
        self._since = self._clock()

    def add(self, index: tuple[int, ...], result: dict) -> None:
        """Hold one point's result; write the held points when there are enough or they
        have waited long enough."""
        if not self._held:
            self._since = self._clock()
        self._held.append((tuple(int(i) for i in index), result))
        if (len(self._held) >= self.max_points
                or self._clock() - self._since >= self.max_seconds):
            self.flush()

    def flush(self) -> None:
        """Write every held point: outputs, then errors, then statuses."""
        held, self._held = self._held, []
        if not held:
            return
        indices = [i for i, _ in held]
        for out in self.outputs:
            arr = self.group[out.name]
            vals = []
            for _, r in held:
                v = r.get("values", {}).get(out.name)
                if out.dim is None:
                    vals.append(np.nan if v is None else float(v))
                else:
                    vec = np.full(arr.shape[-1], np.nan)
                    if v is not None:
                        vec[:len(v)] = v
                    vals.append(vec)
            _write_points(arr, indices, vals)
        _write_points(self.group["error"], indices,
                      [str(r.get("error", "")) for _, r in held])
        _write_points(self.group["status"], indices,
                      [np.int8(r["status"]) for _, r in held])


def _write_points(arr, indices: list, values: list) -> None:
    """Set ``arr[index] = value`` for every point: one read and one write of each chunk
    region the points fall in (regions aligned to the array's chunks along the point
    axes, whole along the trailing ones)."""
    nd = len(indices[0])
    chunks = arr.chunks[:nd]
    by_chunk: dict = {}
    for idx, v in zip(indices, values):
        by_chunk.setdefault(tuple(i // c for i, c in zip(idx, chunks)), []).append((idx, v))
    for key, items in by_chunk.items():
        region = tuple(slice(k * c, min((k + 1) * c, n))
                       for k, c, n in zip(key, chunks, arr.shape[:nd]))
        block = np.array(arr[region])
        for idx, v in items:
            block[tuple(i - r.start for i, r in zip(idx, region))] = v
        arr[region] = block


def write_point(group, index: tuple[int, ...], result: dict, outputs) -> None:
    """Write one point's outputs (NaN where absent), then its error, then its status."""
    values = result.get("values", {})
    for out in outputs:
        arr = group[out.name]
        v = values.get(out.name)
        if out.dim is None:
            arr[index] = np.nan if v is None else float(v)
        else:
            n = arr.shape[-1]
            vec = np.full(n, np.nan)
            if v is not None:
                vec[:len(v)] = v
            arr[index + (slice(None),)] = vec
    group["error"][index] = str(result.get("error", ""))
    group["status"][index] = np.int8(result["status"])
