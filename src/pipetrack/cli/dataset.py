"""``pipetrack dataset``: write randomized sea-like training scenes to a folder.

``pipetrack dataset --n N --out DIR --seed S [--workers W] [--negatives F]``
writes ``DIR/NNNNNN.png`` (BGR image), ``DIR/NNNNNN_mask.png`` (0/255 pipe
mask), ``DIR/NNNNNN.json`` (the sample's parameters and centreline) and
``DIR/dataset.json`` (the settings), with a progress bar. The files depend on
the seed only, not on the number of workers.
"""

from __future__ import annotations

import os
from pathlib import Path

import click

__all__ = ["dataset"]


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
def dataset(n: int, out: Path, seed: int, workers: int | None, negatives: float) -> None:
    """Write N randomized sea-like scenes (image, mask, parameters) to OUT."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from pipetrack.synth import write_dataset

    w = workers if workers is not None else max(1, os.cpu_count() or 1)
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    ) as progress:
        task = progress.add_task("scenes", total=n)
        write_dataset(
            out,
            n=n,
            seed=seed,
            workers=w,
            negatives=negatives,
            progress=lambda k: progress.advance(task, k),
        )
    click.echo(f"wrote {n} samples to {out}")
