"""``main``: the ``explore`` command (its console script and ``python -m explore.app.cli``):
parse, run the command, every user error as one line on stderr."""
from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from typing import Any, Sequence

from explore.app.cli.parser import _ArgumentError, build_parser
from explore.errors import ExploreError

log = logging.getLogger("explore")


def _import_pybullet_quietly() -> None:
    """Import PyBullet with its banner dropped: its C module writes ``pybullet build time:
    ...`` to file descriptor 2 when first imported, a second line on stderr next to a
    one-line error."""
    if "pybullet" in sys.modules:
        return
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet  # noqa: F401  # deferred: PyBullet, imported with its banner dropped, only for a command
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def _sigterm_as_sigint(signum: int, frame: Any) -> None:
    """SIGTERM (a scheduler, ``kill``, a CI timeout) handled as Ctrl-C: a run stops at its
    next tick and writes its results; a bench or sweep terminates its workers and exits 130.
    The SIGINT handler is called here, at once (a ``raise_signal`` from inside a handler waits
    for the next signal check, which a driver blocked on its workers may not make for minutes)."""
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signal.SIGINT, frame)
    else:  # SIG_IGN / SIG_DFL set by someone else: Ctrl-C's default
        raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _sigterm_as_sigint)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        print(f"explore: error: {exc} (see 'explore --help')", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help, --version: printed, nothing to run
        return exc.code if isinstance(exc.code, int) else 0
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        _import_pybullet_quietly()
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a reader that has left is found here, inside the try
        return code
    except ExploreError as exc:
        print(f"explore: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("explore: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `explore ... | head`: the reader left; no traceback, no flush error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # the shell's code for SIGPIPE
