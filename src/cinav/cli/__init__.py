"""The ``cinav`` command line: a thin typer layer over library functions.

Every command parses its options, calls one library function (``cinav reproduce`` calls
:func:`cinav.report.run_reproduce`), prints what it got and picks the exit code. Nothing
else lives here.

Adding a command or a command group means adding a module ``cinav.cli.<name>`` with a
``register(app)`` function (which calls ``app.command()`` or ``app.add_typer(group,
name=...)``) and naming it in :data:`COMMAND_MODULES`. Such modules import the heavy parts
of cinav inside their command functions, so that ``cinav --version`` stays fast.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Annotated

import typer

from cinav import __version__
from cinav.errors import CinavError

__all__ = ["COMMAND_MODULES", "app", "main"]

COMMAND_MODULES: tuple[str, ...] = (
    "reproduce",
    "simulate",
    "places",
    "egomotion",
    "hose",
    "navigation",
    "sweep",
)
"""Modules under :mod:`cinav.cli` whose ``register(app)`` adds their commands."""

app = typer.Typer(
    name="cinav",
    help="Computational-intelligence tools for vision-based navigation of mobile robots.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"cinav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            help="Print the version and exit.",
            callback=_print_version,
            is_eager=True,
        ),
    ] = False,
) -> None:
    """Computational-intelligence tools for vision-based navigation of mobile robots."""


for _module in COMMAND_MODULES:
    importlib.import_module(f"{__name__}.{_module}").register(app)


def _exception_types(typer_name: str, click_name: str) -> tuple[type[BaseException], ...]:
    """typer's own exception class, plus click's where the click package is installed.

    typer ≥ 0.20 vendors click (its usage errors derive from ``typer.TyperException``); older
    typer raises the click package's classes.
    """
    types: list[type[BaseException]] = []
    if hasattr(typer, typer_name):
        types.append(getattr(typer, typer_name))
    try:
        import click.exceptions
    except ImportError:
        pass
    else:
        types.append(getattr(click.exceptions, click_name))
    return tuple(types)


#: The longest error line printed: a message quoting a huge value must not flood the terminal.
MAX_MESSAGE_CHARS = 1000


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (its class name if it has no message), bounded."""
    text = " ".join(str(exc)[: 4 * MAX_MESSAGE_CHARS].split())
    if len(text) > MAX_MESSAGE_CHARS:
        text = text[: MAX_MESSAGE_CHARS - 1] + "…"
    return text or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``cinav`` command line; the console-script entry point.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name; ``sys.argv[1:]`` if omitted.

    Returns
    -------
    int
        The exit code: 0 on success, 1 for a :class:`cinav.CinavError` (printed as one
        line ``cinav: error: <message>`` on stderr, no traceback) or a failed run, 2 for a
        usage error (click's usual message), 130 on Ctrl-C, 143 on SIGTERM (both unwind
        cleanly: temporary files and folders are removed, finished results kept).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    # numba's OpenMP threads spin after each parallel region; on a shared machine that
    # starves the other processes (the ToF render at load 6: 27 frames/s spinning, 50
    # passive). The command line is the application, so it may set this; the library
    # never does, and a caller's own setting wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    with _terminate_as_interrupt():
        return _run(args)


_TERMINATED = "cinav: terminated (SIGTERM); finished files are kept, partial ones removed"
_INTERRUPTED = "cinav: interrupted (Ctrl-C); finished files are kept, partial ones removed"


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every ``finally`` and ``with`` block runs.

    Python's default SIGTERM ends the process at once: temporary folders of atomic writes
    were left behind. Raised as an exception it unwinds like Ctrl-C (a ``BaseException``, not a
    ``KeyboardInterrupt``, which typer would swallow into exit code 130).
    """


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """While the command runs, turn SIGTERM into :class:`Terminated` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise Terminated(f"signal {signum}")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):  # not the main interpreter
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args: list[str]) -> int:
    try:
        rv = app(args=args, prog_name="cinav", standalone_mode=False)
    except CinavError as exc:
        print(f"cinav: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except _exception_types("Exit", "Exit") as exc:
        return int(getattr(exc, "exit_code", 1))
    except _exception_types("Abort", "Abort"):
        print("Aborted!", file=sys.stderr)
        return 1
    except Terminated:
        print(_TERMINATED, file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(_INTERRUPTED, file=sys.stderr)
        return 130
    except OSError as exc:  # a backstop: readers and writers name their files themselves
        where = exc.filename if exc.filename is not None else "a file"
        print(f"cinav: error: {where}: {exc.strerror or _one_line(exc)}", file=sys.stderr)
        return 1
    except _exception_types("TyperException", "ClickException") as exc:
        show = getattr(exc, "show", None)
        if show is not None:
            show()
        else:
            print(f"Error: {_one_line(exc)}", file=sys.stderr)
        return int(getattr(exc, "exit_code", 2))
    # In non-standalone mode click returns the command's return value, or the exit code
    # of an explicit Exit; commands here return None on success. typer turns Ctrl-C into
    # a silent Exit(130), which arrives here as the value 130 (no command returns it).
    if rv == 130 and type(rv) is int:
        print(_INTERRUPTED, file=sys.stderr)
    return rv if type(rv) is int else 0
