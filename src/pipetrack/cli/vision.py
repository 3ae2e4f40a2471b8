"""``pipetrack vision``: the learned segmenter.

Sub-commands::

    pipetrack vision train --data DIR --out model.onnx [--epochs E] [--seed S] [--minutes M]
    pipetrack vision options

``options`` lists every perception option (``GROUP.FIELD``, the key of
``--vision-set`` and of a ``--vision`` TOML file), its type, default and
documentation, generated from :class:`pipetrack.vision.VisionOptions`.

``train`` needs PyTorch (``pip install 'pipetrack[train]'``); the model it
writes runs without it (``perceive(image, method="learned", model=...)``).
"""

from __future__ import annotations

import json
from pathlib import Path

import click

__all__ = ["vision"]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def vision() -> None:
    """Train the learned segmenter; list the perception options."""


@vision.command("options")
def options() -> None:
    """Print every perception option: GROUP.FIELD, type, default and what it does.

    Generated from pipetrack.vision.VisionOptions (its groups' fields and
    docstrings). Set any of them with --vision-set GROUP.FIELD=VALUE on
    analyze, follow and simulate, or in a --vision FILE.toml as
    [GROUP] FIELD = VALUE; a default of None is set back with false.
    """
    from pipetrack.cli._vision_options import option_rows

    rows = option_rows()
    header = ("option", "type", "default", "documentation")
    table = [header, *((r.key, r.type, r.default, r.doc) for r in rows)]
    widths = [max(len(row[i]) for row in table) for i in range(3)]
    for row in table:
        click.echo(
            "  ".join(cell.ljust(w) for cell, w in zip(row[:3], widths, strict=True))
            + "  "
            + row[3]
        )


@vision.command("train")
@click.option("--data", type=click.Path(file_okay=False, exists=True, path_type=Path),
              required=True, help="A folder written by `pipetrack dataset`.")  # fmt: skip
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="The ONNX file to write (a JSON of the same name goes beside it).")  # fmt: skip
@click.option("--epochs", type=click.IntRange(min=1), default=14, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True, help="Training seed.")
@click.option("--minutes", type=click.FloatRange(min=0.1), default=None,
              help="Stop after the epoch that passes this wall time.")  # fmt: skip
@click.option("--crop", default="64x96", show_default=True,
              help="Train on random ROWSxCOLS windows (multiples of 16), or 'none'.")  # fmt: skip
@click.option("--threads", type=click.IntRange(min=1), default=None, help="PyTorch CPU threads.")
@click.option("--resume", is_flag=True, help="Continue from the checkpoint beside --out.")
@click.option("--init", type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
              help="Start from an earlier run's .ckpt.pt weights (fresh schedule).")  # fmt: skip
@click.option("--lr", type=click.FloatRange(min=0.0, min_open=True), default=4e-3,
              show_default=True, help="Peak learning rate.")  # fmt: skip
@click.option("--realset", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Realset folder to score the model on (default: $PIPETRACK_REALSET or "
              "../shared/realset; skipped when absent).")  # fmt: skip
def train(data: Path, out: Path, epochs: int, seed: int, minutes: float | None,
          crop: str, threads: int | None, resume: bool, init: Path | None, lr: float,
          realset: Path | None) -> None:  # fmt: skip
    """Train the U-Net on DATA and export it to OUT (ONNX) with its JSON record."""
    from pipetrack.learn.realset import default_realset, score_realset
    from pipetrack.learn.train import train_segmenter

    window: tuple[int, int] | None = None
    if crop.lower() != "none":
        try:
            r, c = (int(v) for v in crop.lower().split("x"))
        except ValueError:
            raise click.BadParameter(f"expected ROWSxCOLS or 'none', got {crop!r}") from None
        if r % 16 or c % 16 or not (16 <= r <= 144 and 16 <= c <= 192):
            raise click.BadParameter(f"expected multiples of 16 within 144x192, got {crop!r}")
        window = (r, c)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = train_segmenter(data, out, epochs=epochs, seed=seed, minutes=minutes,
                             threads=threads, resume=resume, init=init, lr=lr, crop=window,
                             log=click.echo)  # fmt: skip
    folder = realset if realset is not None else default_realset()
    if (folder / "manifest.csv").is_file():
        record["realset"] = score_realset(folder, model=str(out))
        out.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        for method, splits in record["realset"].items():
            for split, s in sorted(splits.items()):
                pipes = f"{s['pipes_ok']}/{s['pipes']} pipes ok"
                lost = f"{s['negatives_lost']}/{s['negatives']} negatives lost"
                click.echo(f"realset {split} {method}: {pipes}, {lost}, IoU {s['iou']}")
    else:
        click.echo(f"realset not found at {folder}: not scored")
    click.echo(f"wrote {out} and {out.with_suffix('.json')}")
