"""The ``pipetrack`` command line.

Exit codes (documented in ``docs/cli/index.md``):

* 0 -- success (a bare ``pipetrack`` prints the help);
* 1 -- runtime failure (some frames failed, a run could not finish);
* 2 -- bad usage or bad input (unknown option, unreadable file, invalid value);
* 130 -- interrupted by Ctrl-C (SIGINT), 143 -- by SIGTERM (128 + the signal).

Every exit other than 0 says why in one line on stderr, terminal or not:
user errors name the file or parameter, the bad value and what was
expected; ``--debug`` shows the Python traceback instead. Ctrl-C and SIGTERM
stop a command cleanly (``pipetrack tune`` kills its workers and keeps its
checkpoint) and print ``pipetrack: interrupted (...)``. This module imports
nothing heavy: :func:`main` installs its signal handlers first, then imports
click and the sub-command (``pipetrack.cli._app``).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, NoReturn

from pipetrack.cli._signals import (
    EXIT_FAILURE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    EXIT_USAGE,
    Interrupted,
    exit_status,
    interrupt_on_signals,
    received_signal,
    signal_label,
)
from pipetrack.errors import PipetrackError, PipetrackRuntimeError

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.cli._app import cli

__all__ = [
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "Interrupted",
    "cli",
    "main",
]


def __getattr__(name: str) -> Any:
    if name == "cli":  # the click group, imported on first use
        from pipetrack.cli._app import cli

        return cli
    raise AttributeError(f"module 'pipetrack.cli' has no attribute {name!r}")


def _fail(message: str, code: int) -> NoReturn:
    print(f"pipetrack: error: {message}", file=sys.stderr, flush=True)
    sys.exit(code)


def _interrupted(detail: str = "") -> NoReturn:
    sig = received_signal()
    line = f"pipetrack: interrupted ({signal_label(sig)})"
    print(f"{line} {detail}" if detail else line, file=sys.stderr, flush=True)
    sys.exit(exit_status(sig))


class _AbsentError(Exception):
    """Stands in for an exception class this click version does not have."""


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; the console-script entry point.

    Parameters
    ----------
    argv
        Arguments without the program name; ``None`` reads ``sys.argv``.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    with interrupt_on_signals():
        _run(args, debug="--debug" in args)


def _run(args: list[str], *, debug: bool) -> NoReturn:
    try:
        import click

        from pipetrack.cli._app import cli
    except KeyboardInterrupt:
        _interrupted()
    # click >= 8.2 raises this for a group called without a command (click 8.1 exits 0)
    no_args: type[Exception] = getattr(click.exceptions, "NoArgsIsHelpError", _AbsentError)
    try:
        rv: Any = cli.main(args=args, prog_name="pipetrack", standalone_mode=False)
    except Interrupted as exc:
        _interrupted(exc.detail)
    except KeyboardInterrupt:  # before or after the sub-command ran
        _interrupted()
    except click.exceptions.Abort:  # click's name for a Ctrl-C while it parsed the options
        _interrupted()
    except no_args as exc:  # `pipetrack fis`: its help, and success
        ctx = getattr(exc, "ctx", None)
        click.echo(ctx.get_help() if ctx is not None else "")
        sys.exit(EXIT_OK)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except PipetrackRuntimeError as exc:
        if debug:
            raise
        _fail(str(exc), EXIT_FAILURE)
    except (PipetrackError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        if debug:
            raise
        _fail(str(exc), EXIT_USAGE)
    except Exception as exc:
        from concurrent.futures.process import BrokenProcessPool

        if not isinstance(exc, BrokenProcessPool):
            raise
        if received_signal() is not None:  # a signal to the whole group reached a worker first
            _interrupted()
        if debug:
            raise
        _fail(f"a worker process ended abruptly (killed, or out of memory?): {exc}", EXIT_FAILURE)
    sys.exit(rv if isinstance(rv, int) else EXIT_OK)
