"""``pipetrack dataset``: write randomized sea-like training scenes to a folder.

``pipetrack dataset --n N --out DIR --seed S [--workers W] [--negatives F]
[--sim-frac F]`` writes ``DIR/NNNNNN.png`` (BGR image), ``DIR/NNNNNN_mask.png`` (0/255 pipe
mask), ``DIR/NNNNNN.json`` (the sample's parameters and centreline) and
``DIR/dataset.json`` (the settings), with a progress bar. The files depend on
the seed only, not on the number of workers. ``--sim-frac`` makes that share
of the samples the simulator's own frames (development scenarios only, never
the held-out suites: :mod:`pipetrack.sim.frames`).
"""

from __future__ import annotations

import os
from pathlib import Path

import click

from pipetrack.errors import ConfigError

__all__ = ["dataset"]


def _fraction(ctx: click.Context, param: click.Parameter, value: str) -> float:
    """``--sim-frac``: a fraction in [0, 1], or a one-line usage error (exit 2)."""
    try:
        frac = float(value)
    except ValueError:
        frac = float("nan")
    if not 0.0 <= frac <= 1.0:
        raise ConfigError(f"--sim-frac: expected a fraction in [0, 1], got {value!r}")
    return frac


@click.command(name="dataset")
@click.option("--n", "n", type=click.IntRange(min=1), required=True, help="Number of samples.")
@click.option(
    "--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="Folder."
)
@click.option("--seed", type=int, default=0, show_default=True, help="Dataset seed.")
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Processes (default: the number of CPUs).",
)
@click.option(
    "--negatives",
    type=click.FloatRange(0.0, 1.0),
    default=0.2,
    show_default=True,
    help="Share of samples with no pipe in view.",
)
@click.option(
    "--sim-frac",
    "sim_frac",
    default="0",
    show_default=True,
    callback=_fraction,
    help="Share of samples rendered by the simulator (development scenarios only).",
)
def dataset(
    n: int, out: Path, seed: int, workers: int | None, negatives: float, sim_frac: float
) -> None:
    """Write N randomized sea-like scenes (image, mask, parameters) to OUT."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from pipetrack.learn.scenes import write_scenes

    w = workers if workers is not None else max(1, os.cpu_count() or 1)
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    ) as progress:
        task = progress.add_task("scenes", total=n)
        write_scenes(
            out,
            n=n,
            seed=seed,
            workers=w,
            negatives=negatives,
            sim_frac=sim_frac,
            progress=lambda k: progress.advance(task, k),
        )
    click.echo(f"wrote {n} samples to {out}")
