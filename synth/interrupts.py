"""Interrupts: SIGINT and SIGTERM stop a command promptly and cleanly.

The command-line tools (``synth``, ``tracker``) route both signals to one
handler that raises :class:`Interrupted` (a ``KeyboardInterrupt``) in the main
thread, so every ``with``/``finally`` on the way out runs: partial outputs are
removed, the writer thread is stopped, the GL context is released.  The command
then prints one line and exits with 128 + the signal number (130, 143).

A signal is *sticky*: once received it stays :func:`pending`.  Code that swallows
the exception (trimesh wraps its optional imports in ``except BaseException``)
cannot make it vanish — :func:`checkpoint` raises it again, an output is never
committed while one is pending (:class:`synth.outputs.OutputDir`), and
:func:`run_command` reports any exception that escapes while one is pending as
the interrupt it is.  Inside :func:`deferred` a signal is only recorded and is
raised when the block ends: for imports of libraries that swallow exceptions, and
for the few renames of a commit.

Stdlib only: the CLI modules import this first, before their heavy imports, and
:func:`install_for_console` defers signals that arrive while those load.
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from typing import Callable, Iterator, Sequence

__all__ = ["Interrupted", "SIGNALS", "install_for_console", "run_command", "pending", "checkpoint", "deferred",
           "shielded"]

#: The signals handled: Ctrl-C and a polite kill.
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_pending: int | None = None  # the first signal received, until the command ends
_depth = 0  # > 0: inside deferred(); a signal is only recorded
_console = False  # handlers installed by install_for_console (the process is a command)


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread on SIGINT or SIGTERM; ``exit_status`` is 128 + signum."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        super().__init__(f"interrupted by {signal.Signals(self.signum).name}")

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


def _handler(signum: int, frame) -> None:
    global _pending
    if _pending is None:
        _pending = signum
    if _depth == 0:
        raise Interrupted(_pending)


def _is_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _install() -> None:
    for s in SIGNALS:
        signal.signal(s, _handler)


def install_for_console(module_name: str, prog: str) -> None:
    """Install the handlers, deferring, if this process *is* the command ``prog``.

    Called at the top of a CLI module before its heavy imports (numpy, OpenCV:
    about a second): a signal while they load is recorded and reported when
    :func:`run_command` starts, instead of a traceback from inside an import.
    Importing the module as a library (tests) changes nothing.
    """
    global _console, _depth
    script = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    if _console or not _is_main_thread():
        return
    if module_name == "__main__" or script.removesuffix(".exe") == prog:
        # deferring first: a signal while the handlers go in is recorded, not raised from inside this call
        _depth += 1
        _install()
        _console = True


def pending() -> int | None:
    """The signal received since the command started, or None."""
    return _pending


def checkpoint() -> None:
    """Raise :class:`Interrupted` if a signal is pending (even one already swallowed)."""
    if _pending is not None:
        raise Interrupted(_pending)


@contextlib.contextmanager
def shielded() -> Iterator[None]:
    """Signals inside the block are only recorded and stay pending; never raises: for
    clean-up on the way out, which must finish (no effect outside the main thread)."""
    global _depth
    if not _is_main_thread():
        yield
        return
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Like :func:`shielded`, then a pending signal is raised when the outermost such
    block ends normally."""
    with shielded():
        yield
    if _depth == 0 and _is_main_thread():
        checkpoint()


def run_command(prog: str, main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None) -> int:
    """Run a CLI ``main(argv)`` with SIGINT/SIGTERM handled; return its exit status.

    On a signal: one line on stderr and 128 + signum (130 SIGINT, 143 SIGTERM).
    Called from a library (tests), the previous handlers are restored afterwards.
    """
    global _depth, _pending
    if not _is_main_thread():
        return main(argv)
    previous = None if _console else {s: signal.getsignal(s) for s in SIGNALS}
    _install()
    _depth = 0  # ends install_for_console's deferral of the start-up imports
    try:
        checkpoint()  # a signal during the imports
        status = main(argv)
        checkpoint()  # one swallowed on the way (the command may have finished its output)
        return status
    except BaseException as exc:
        _depth += 1  # a second signal while reporting is only recorded
        signum = _pending if _pending is not None else (signal.SIGINT if isinstance(exc, KeyboardInterrupt) else None)
        if signum is None:
            raise
        print(f"{prog}: interrupted by {signal.Signals(signum).name}; stopped (no partial output left)",
              file=sys.stderr, flush=True)
        return 128 + signum
    finally:
        _depth = 1  # until the process exits (or the handlers are restored), signals are only recorded
        if previous is not None:
            for s, h in previous.items():
                signal.signal(s, h)
            _depth, _pending = 0, None
