"""The ``pipetrack`` click group: the sub-command table and the global options.

:func:`pipetrack.cli.main` imports this module only after it has installed
its signal handlers, so that a Ctrl-C or SIGTERM while click and the
sub-commands import is handled like one during a run. Sub-commands live in
their own modules and are imported only when invoked, so ``pipetrack --help``
starts quickly.
"""

from __future__ import annotations

import importlib
from typing import Any

import click

from pipetrack._version import __version__
from pipetrack.cli._signals import EXIT_FAILURE, Interrupted
from pipetrack.errors import PipetrackRuntimeError

__all__ = ["LazyGroup", "cli"]

# name -> (module, attribute, one-line help shown by ``pipetrack --help``)
_COMMANDS: dict[str, tuple[str, str, str]] = {
    "demo": ("pipetrack.cli.demo", "demo", "Run the paper's experiment end to end (make demo)."),
    "simulate": ("pipetrack.cli.simulate", "simulate", "Run a tracking mission in the simulator."),
    "analyze": ("pipetrack.cli.analyze", "analyze", "Run perception and steering over footage."),
    "tune": ("pipetrack.cli.tune", "tune", "Tune a fuzzy system by simulation or demonstrations."),
    "fis": ("pipetrack.cli.fis", "fis", "Inspect, evaluate, convert and plot fuzzy systems."),
    "dataset": ("pipetrack.cli.dataset", "dataset", "Write randomized sea-like training scenes."),
    "vision": ("pipetrack.cli.vision", "vision", "Train and inspect the learned segmenter."),
    "follow": (
        "pipetrack.cli.follow",
        "follow",
        "Drive an ArduSub vehicle over MAVLink along the pipe.",
    ),
    "vehicle-sim": (
        "pipetrack.cli.vehicle_sim",
        "vehicle_sim",
        "Run the simulator as an ArduSub vehicle on MAVLink.",
    ),
}

#: What exit code 1 means for a command that returns it without raising an error
#: (``analyze``: docs/cli/analyze.md), said on stderr whether or not it is a terminal.
_FAILURE_MEANING: dict[str, str] = {
    "analyze": "some frames could not be read or processed, or the run stopped on an error "
    "(the summary's frames_failed and stopped_by say which)",
}


class LazyGroup(click.Group):
    """A click group whose sub-commands are imported on first use.

    A ``KeyboardInterrupt`` (Ctrl-C, or SIGTERM through
    :func:`pipetrack.cli.main`'s handler) leaves :meth:`invoke` as
    :class:`~pipetrack.cli.Interrupted`, before click can turn it into
    "Aborted!", and a command's return value 1 as a
    :class:`~pipetrack.errors.PipetrackRuntimeError` saying what 1 means for
    it, so that :func:`~pipetrack.cli.main` says why on stderr (a command
    that prints its report only to a terminal would otherwise exit 1 in
    silence).
    """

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

    def invoke(self, ctx: click.Context) -> Any:
        try:
            rv = super().invoke(ctx)
        except KeyboardInterrupt:
            raise Interrupted() from None
        name = ctx.invoked_subcommand
        if type(rv) is int and rv == EXIT_FAILURE and name is not None:
            raise PipetrackRuntimeError(
                f"{name}: {_FAILURE_MEANING.get(name, 'the run did not finish cleanly')}"
            )
        return rv


@click.group(
    cls=LazyGroup,
    invoke_without_command=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)
@click.version_option(__version__, "--version", prog_name="pipetrack")
@click.option("--debug", is_flag=True, help="Show Python tracebacks for errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """pipetrack: follow a seabed pipeline by vision and fuzzy reasoning.

    Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input,
    130 interrupted (Ctrl-C), 143 terminated (SIGTERM).
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    if ctx.invoked_subcommand is None:  # bare `pipetrack`: the help, and success
        click.echo(ctx.get_help())
        ctx.exit(0)
