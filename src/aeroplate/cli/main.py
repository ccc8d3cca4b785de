"""The entry points: the threading policy, Ctrl-C and SIGTERM, warnings, and the exit status
of every command (the failure contract of :mod:`aeroplate.errors`)."""

from __future__ import annotations

import sys

import typer

from .common import _STATE, app  # noqa: F401


# ----------------------------------------------------------------------------- entry points

def limit_blas_threads() -> None:
    """The package's threading policy (:mod:`aeroplate.runtime`), validated before any
    work: a bad ``AEROPLATE_BLAS_THREADS`` exits 2, and the BLAS libraries' own variables
    are set to the policy's thread count where unset, before numpy is imported, so that
    the BLAS starts no thread it will not use."""
    from ..runtime import configure_environment
    configure_environment()


def _on_sigint(signum, frame):
    _STATE["interrupted"] = True
    raise KeyboardInterrupt


def _on_sigterm(signum, frame):
    """SIGTERM (``kill``, a batch system's time limit) stops a run as Ctrl-C does: workers
    stopped, partial files removed, what is complete kept; the exit code is then 143."""
    from ..runtime import defer_stop
    _STATE["interrupted"] = _STATE["terminated"] = True
    if not defer_stop():
        raise KeyboardInterrupt


def _unraisable_stop(previous):
    """The ``sys.unraisablehook`` of a run.  A Ctrl-C or SIGTERM whose KeyboardInterrupt
    lands in a callback Python cannot raise from (a garbage-collector callback of dask's,
    ``distributed.gc``) is not printed as an ignored exception with its traceback, and it
    is delivered again to the main thread: dropped, it had let a sweep run on to its end
    (a SIGTERM 1.5 s after the start was lost 2 times in 6).  Any other exception goes to
    ``previous``."""
    def hook(u):
        if not isinstance(u.exc_value, KeyboardInterrupt):
            return previous(u)
        import _thread
        import signal
        import threading
        # this process's handler (_on_sigterm or _on_sigint) runs again in the main thread,
        # 50 ms later: called from here, its KeyboardInterrupt would be swallowed too;
        # nothing happens when the signal is ignored or default by then
        again = threading.Timer(0.05, _thread.interrupt_main,
                                (signal.SIGTERM if _STATE.get("terminated") else signal.SIGINT,))
        again.daemon = True
        again.start()
    return hook


def _show_warning(previous):
    """``warnings.showwarning`` of a run: the package's own warnings (a damaged cache entry
    rebuilt, a cache that cannot be written) as one ``warning: ...`` line on stderr, never
    on stdout; any other warning as ``previous`` shows it."""
    from ..errors import AeroplateWarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, AeroplateWarning):
            sys.stderr.write(f"warning: {message}\n")
        else:
            previous(message, category, filename, lineno, file, line)
    return show


def _stopped() -> int:
    """Say why the run stopped (Ctrl-C or SIGTERM) and return the shell's exit code."""
    if _STATE.get("terminated"):
        sys.stderr.write("terminated (SIGTERM)\n")
        return 143
    sys.stderr.write("interrupted\n")
    return 130


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with the given arguments; returns the exit code (for tests and scripts)."""
    import signal
    import threading
    from ..errors import AeroplateError
    try:
        limit_blas_threads()
    except AeroplateError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    command = typer.main.get_command(app)
    _STATE.update(quiet=False, debug=False, interrupted=False, terminated=False)
    if not (sys.argv[1:] if argv is None else argv):
        argv = ["--help"]  # no command: the help, not an error
    # Remember a Ctrl-C even where a library swallows the KeyboardInterrupt it raises (a
    # SIGINT ignored by the parent, as for a shell's background job, stays ignored).
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
    previous_term = signal.getsignal(signal.SIGTERM)
    if previous_term is signal.SIG_DFL and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _on_sigterm)
    unraisable = sys.unraisablehook
    sys.unraisablehook = _unraisable_stop(unraisable)
    import warnings
    shown = warnings.showwarning
    warnings.showwarning = _show_warning(shown)
    try:
        code = _dispatch(command, argv, AeroplateError)
    finally:
        warnings.showwarning = shown
        sys.unraisablehook = unraisable
        if previous is signal.default_int_handler:
            signal.signal(signal.SIGINT, previous)
        if previous_term is signal.SIG_DFL and \
                threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous_term)
    if _STATE["interrupted"] and code not in (130, 143):
        return _stopped()
    return code


def _bad_value(exc, argv) -> str | None:
    """The text given to the option a click usage error names, from the command line."""
    opts = getattr(getattr(exc, "param", None), "opts", None) or []
    argv = list(argv or [])
    if "--" in argv:  # what follows is not options
        argv = argv[:argv.index("--")]
    for i in range(len(argv) - 1, -1, -1):  # the last occurrence is the one used
        item = argv[i]
        for opt in opts:
            if item == opt and i + 1 < len(argv):
                return argv[i + 1]
            if opt.startswith("--") and item.startswith(opt + "="):
                return item[len(opt) + 1:]
    return None


def _dispatch(command, argv, AeroplateError) -> int:
    """Run the command; its exit status from the failure contract (:mod:`aeroplate.errors`):
    0 done, 1 a computation stopped, 2 bad input or usage, 69 the cluster unavailable,
    70 an internal error, 74 cannot read or write, 130 / 143 interrupted / terminated."""
    from ..errors import (EXIT_INTERNAL, EXIT_IO, EXIT_STOPPED, EXIT_USAGE, StoppedError,
                         exit_status)
    try:
        # without standalone mode click returns the status of a typer.Exit (_outcome's 1)
        code = command.main(args=argv, prog_name="aeroplate", standalone_mode=False)
        if isinstance(code, int) and code:
            return _stopped() if code in (130, 143) else code
    except AeroplateError as exc:
        code = exit_status(exc)
        head = "stopped" if isinstance(exc, StoppedError) else "error"
        sys.stderr.write(f"{head}: {exc}\n")
        return code
    except KeyboardInterrupt:
        return _stopped()
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except OSError as exc:  # one no writer turned into a StorageError: still the disk's
        if _STATE["debug"]:
            raise
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"error: cannot read or write{where}: {exc.strerror or exc}\n")
        return EXIT_IO
    except Exception as exc:  # an unexpected error: one line unless --debug
        if _interrupted(exc):  # Ctrl-C inside compiled code surfaces as its SystemError
            return _stopped()
        # The click layer (typer vendors its own click): usage errors and Ctrl-C at a prompt.
        if type(exc).__name__ == "Abort":
            return _stopped()
        if type(exc).__name__ == "NoArgsIsHelpError":  # a group without its command: its
            text = exc.format_message().strip()         # help (typer has printed it), as
            if text:                                    # 'aeroplate' alone, not an error
                sys.stdout.write(text + "\n")
            return 0
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):  # usage error
            message = " ".join(exc.format_message().split())
            value = _bad_value(exc, sys.argv[1:] if argv is None else argv)
            if value is not None and repr(value) not in message:
                message += f"; got {value!r}"
            ctx = getattr(exc, "ctx", None)
            where = getattr(ctx, "command_path", None) or "aeroplate"
            sys.stderr.write(f"error: {message} (see '{where} --help')\n")
            return EXIT_USAGE
        if _STATE["debug"]:
            raise
        sys.stderr.write(f"internal error: {type(exc).__name__}: {exc} (a bug: please report "
                         "it; run with --debug for the traceback)\n")
        return EXIT_INTERNAL
    assert EXIT_STOPPED == 1  # a stopped result exits through typer.Exit(1) (_outcome)
    return 0


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt lies in the chain of causes of an exception."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def run() -> None:
    """Console entry point."""
    raise SystemExit(main())
