"""Command-line interface: parse -> validate -> call -> print or write.

One module per family of commands, each thin over the library: :mod:`.common` (the app,
options, output, progress), :mod:`.case`, :mod:`.structure`, :mod:`.coupled`,
:mod:`.studies`, :mod:`.cache`, and :mod:`.main` (entry points and exit statuses).

Nothing physical is decided here: every command checks its arguments and
output paths (before any model is built), calls one library function and
prints the result's ``to_dict()`` (under ``--json``, exactly one JSON object
on stdout) or a short table.  Errors a user can cause print one line and exit
with status 2; Ctrl-C prints "interrupted" and exits with 130 (SIGTERM: "terminated
(SIGTERM)", 143); ``--debug``
shows the traceback of an unexpected error.  Progress goes to stderr (a bar
on a terminal, plain lines otherwise) and ``--quiet`` silences it.
"""

from __future__ import annotations

import sys  # noqa: F401  (tests patch cli.sys.stderr)

# registers the commands, in order
from . import case, coupled, structure, studies, cache  # noqa: F401
from .common import (_STATE, Progress, _table, app, emit, say)  # noqa: F401
from .coupled import _interval  # noqa: F401
from .main import (_on_sigterm, _unraisable_stop, limit_blas_threads, main,  # noqa: F401
                   run)
