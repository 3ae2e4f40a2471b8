"""The ``pipetrack`` command line.

Exit codes (documented in ``docs/cli/index.md``):

* 0 -- success;
* 1 -- runtime failure (some frames failed, a run could not finish);
* 2 -- bad usage or bad input (unknown option, unreadable file, invalid value).

User errors print one line on stderr naming the file or parameter, the bad
value and what was expected; ``--debug`` shows the Python traceback instead.
Sub-commands live in their own modules and are imported only when invoked,
so ``pipetrack --help`` starts quickly.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any, NoReturn

import click

from pipetrack._version import __version__
from pipetrack.errors import PipetrackError, PipetrackRuntimeError

__all__ = ["EXIT_FAILURE", "EXIT_OK", "EXIT_USAGE", "cli", "main"]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2

# name -> (module, attribute, one-line help shown by ``pipetrack --help``)
_COMMANDS: dict[str, tuple[str, str, str]] = {
    "demo": ("pipetrack.cli.demo", "demo", "Run the paper's experiment end to end (make demo)."),
    "simulate": ("pipetrack.cli.simulate", "simulate", "Run a tracking mission in the simulator."),
    "analyze": ("pipetrack.cli.analyze", "analyze", "Run perception and steering over footage."),
    "tune": ("pipetrack.cli.tune", "tune", "Tune a fuzzy system by simulation or demonstrations."),
    "fis": ("pipetrack.cli.fis", "fis", "Inspect, evaluate, convert and plot fuzzy systems."),
    "dataset": ("pipetrack.cli.dataset", "dataset", "Write randomized sea-like training scenes."),
    "vision": ("pipetrack.cli.vision", "vision", "Train and inspect the learned segmenter."),
}


class LazyGroup(click.Group):
    """A click group whose sub-commands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(_COMMANDS))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in _COMMANDS:
            module_name, attr, _ = _COMMANDS[cmd_name]
            module = importlib.import_module(module_name)
            command: click.Command = getattr(module, attr)
            return command
        return super().get_command(ctx, cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # Short help from the table, so --help imports no sub-command.
        rows = [(name, _COMMANDS[name][2]) for name in sorted(_COMMANDS)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="pipetrack")
@click.option("--debug", is_flag=True, help="Show Python tracebacks for errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """pipetrack: follow a seabed pipeline by vision and fuzzy reasoning.

    Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input.
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


def _fail(message: str, code: int) -> NoReturn:
    click.echo(f"pipetrack: error: {message}", err=True)
    sys.exit(code)


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; the console-script entry point.

    Parameters
    ----------
    argv
        Arguments without the program name; ``None`` reads ``sys.argv``.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    try:
        rv: Any = cli.main(args=args, prog_name="pipetrack", standalone_mode=False)
    except click.exceptions.Abort:
        _fail("aborted", 130)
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
    except KeyboardInterrupt:
        _fail("interrupted", 130)
    sys.exit(rv if isinstance(rv, int) else EXIT_OK)
