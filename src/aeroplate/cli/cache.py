"""Commands on the disk cache: ``aeroplate cache info`` and ``aeroplate cache clear``."""

from __future__ import annotations

from .common import _App, app, emit, Flag, JsonOption, say

cache_app = _App(no_args_is_help=True, help="The disk cache of built models: what it holds, "
                                            "and clearing it.")
app.add_typer(cache_app, name="cache")


def _gb(n: int) -> str:
    return f"{n / 2**30:.2f} GiB"


@cache_app.command("info")
def cache_info(json_out: bool = JsonOption) -> None:
    """Where the cache is, and what it holds: entries this version reads, and stale ones.

    Stale entries were written by other versions or sources of the package, which this
    one never reads."""
    from ..cache import contents
    c = contents()
    if json_out:
        emit(c.to_dict())
        return
    if c.directory is None:
        say("cache: off (AEROPLATE_CACHE_DIR=off)")
        return
    say(f"cache: {c.directory}")
    say(f"  {c.entries} entries, {_gb(c.bytes)}")
    say(f"  read by this version: {c.current_entries} ({_gb(c.current_bytes)})")
    hint = "; 'aeroplate cache clear --stale' removes them" if c.stale_entries else ""
    say(f"  of other versions or sources, never read by this one: {c.stale_entries} "
        f"({_gb(c.stale_bytes)}){hint}")
    if c.leftover_files:
        say(f"  left by runs killed while writing: {c.leftover_files} "
            f"({_gb(c.leftover_bytes)}); 'aeroplate cache clear' removes them")


@cache_app.command("clear")
def cache_clear(stale: bool = Flag(False, "--stale", help="Only the entries this version "
                                   "never reads (other versions or sources)."),
                json_out: bool = JsonOption) -> None:
    """Remove the cache's entries (--stale: only those this version never reads).

    The next run builds its model again; the leftovers of runs killed while writing an
    entry are removed either way."""
    from ..cache import clear
    removed, kept = clear(stale_only=stale)
    if json_out:
        emit({"directory": removed.directory, "stale_only": stale,
              "removed_entries": removed.entries + removed.leftover_files,
              "removed_bytes": removed.bytes, "remaining_entries": kept.entries,
              "remaining_bytes": kept.bytes})
        return
    if removed.directory is None:
        say("cache: off (AEROPLATE_CACHE_DIR=off); nothing to remove")
        return
    say(f"removed {removed.entries + removed.leftover_files} files ({_gb(removed.bytes)}) "
        f"from {removed.directory}; {kept.entries} entries ({_gb(kept.bytes)}) remain")
