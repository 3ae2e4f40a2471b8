"""Survey batches: many sources, one records file and summary each, resumable.

:func:`expand_sources` turns what a user types (files, globs, folders of
videos or bags, text files listing sources) into a list of sources;
:func:`run_batch` analyses each one on its own (:func:`pipetrack.analyze`)
into ``OUT/<name>.jsonl`` and ``OUT/<name>.summary.json`` and writes a
combined ``OUT/batch.summary.json``.

Resuming: a source is finished when its completion marker
``OUT/<name>.done.json`` exists; it is written last, after the records and
the summary were renamed into place (both are written under temporary
names first), so a run stopped at any moment, or a cluster worker lost in
the middle of a source, leaves no file that looks finished. A re-run skips
the finished sources and analyses the others again from their start. The
names are kept in ``OUT/batch.json``, so a re-run maps every source to the
same files even when the list grew.

A source that fails (unreadable, not a video, a bag without an image topic,
an error inside the analysis) is recorded in ``OUT/<name>.error.json`` and
in the combined summary, and the other sources go on; it is tried again on
the next run.

Sources run through any executor with an ordered ``map`` (a process pool,
a Dask cluster's executor: :mod:`pipetrack.cluster`); every task writes its
own files, so the workers need the output folder on a shared file system.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import re
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

from pipetrack.errors import ConfigError, PipetrackError, SourceError
from pipetrack.io.naming import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS, natural_sorted
from pipetrack.io.writers import OutputError

__all__ = [
    "BAG_EXTENSIONS",
    "LIST_EXTENSIONS",
    "BatchOptions",
    "BatchOutcome",
    "BatchTask",
    "SourceOutcome",
    "assign_names",
    "expand_sources",
    "run_batch",
    "run_batch_task",
]

#: Files read as ROS bags in a batch (a ROS 2 bag is a folder with metadata.yaml).
BAG_EXTENSIONS = frozenset({".bag"})
#: Files read as lists of sources, one a line (``#`` starts a comment).
LIST_EXTENSIONS = frozenset({".txt", ".list", ".lst"})

MANIFEST_NAME = "batch.json"
COMBINED_NAME = "batch.summary.json"


class _Executor(Protocol):
    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any], /) -> Iterable[Any]: ...


@dataclass(frozen=True)
class BatchOptions:
    """The analysis options of every source of a batch (picklable; see :func:`pipetrack.analyze`).

    Attributes
    ----------
    fis
        The steering system: a file path or a shipped name; ``None`` the default.
    band, polarity, memory, segments, vision, fps, max_frames, duration_s
        As :func:`pipetrack.analyze` takes them.
    fmt
        Records format: ``"jsonl"`` or ``"csv"``.
    """

    fis: str | None = None
    band: tuple[int, int] | None = None
    polarity: str | None = None
    memory: bool = True
    segments: Any = None
    vision: Any = None
    fps: float | None = None
    max_frames: int | None = None
    duration_s: float | None = None
    fmt: str = "jsonl"


@dataclass(frozen=True)
class BatchTask:
    """One source of a batch: where it comes from and where its results go.

    Attributes
    ----------
    source
        The source string (:func:`pipetrack.io.open_source`).
    name
        The name of its files in ``out_dir``.
    out_dir
        The batch folder.
    options
        The analysis options.
    """

    source: str
    name: str
    out_dir: str
    options: BatchOptions


@dataclass(frozen=True)
class SourceOutcome:
    """What became of one source.

    Attributes
    ----------
    source, name
        The source and the name of its files.
    state
        ``"done"`` (analysed now), ``"skipped"`` (finished by an earlier
        run) or ``"failed"``.
    records, frames_found, frames_low_confidence, frames_lost, frames_failed
        Counts from its summary (0 for a failed source).
    wall_time_s
        Its analysis time.
    error
        Why it failed, else ``None``.
    files
        Its records, summary and marker (or error) files.
    """

    source: str
    name: str
    state: str
    records: int = 0
    frames_found: int = 0
    frames_low_confidence: int = 0
    frames_lost: int = 0
    frames_failed: int = 0
    wall_time_s: float = 0.0
    error: str | None = None
    files: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class BatchOutcome:
    """A batch's outcome.

    Attributes
    ----------
    sources
        One :class:`SourceOutcome` per source, in order.
    summary_path
        The combined summary written (``batch.summary.json``).
    """

    sources: tuple[SourceOutcome, ...]
    summary_path: Path

    @property
    def failed(self) -> list[SourceOutcome]:
        """The sources that failed."""
        return [s for s in self.sources if s.state == "failed"]

    @property
    def exit_code(self) -> int:
        """0 if every source finished with no failed frame, else 1."""
        bad = any(s.state == "failed" or s.frames_failed > 0 for s in self.sources)
        return 1 if bad else 0


# -- which sources -------------------------------------------------------------
def _is_ros2_bag(path: Path) -> bool:
    return path.is_dir() and (path / "metadata.yaml").is_file()


def _as_source(path: Path) -> str:
    """A path as a source string: ``bag:`` for bags, else the path."""
    if path.suffix.lower() in BAG_EXTENSIONS or _is_ros2_bag(path):
        return f"bag:{path}"
    return str(path)


def _from_folder(folder: Path) -> list[str]:
    """A folder's videos and bags, one source each; a folder of images is one source."""
    entries = natural_sorted(folder.iterdir())
    many = [
        p
        for p in entries
        if (p.is_file() and p.suffix.lower() in VIDEO_EXTENSIONS | BAG_EXTENSIONS)
        or _is_ros2_bag(p)
    ]
    if many:
        return [_as_source(p) for p in many]
    if any(p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS for p in entries):
        return [str(folder)]
    raise SourceError(f"{folder}: the folder holds no video, bag or image file")


def _from_list(path: Path) -> list[str]:
    """The sources a text file lists, one a line; relative paths are from its folder."""
    out: list[str] = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SourceError(f"{path}: cannot be read as a list of sources ({exc})") from None
    for number, raw in enumerate(lines, start=1):
        line = re.split(r"(?:^|\s)#", raw, maxsplit=1)[0].strip()
        if not line:
            continue
        if "://" in line:
            out.append(line)
            continue
        if line.startswith("bag:"):
            rest = line[len("bag:") :]
            out.append(line if Path(rest).is_absolute() else f"bag:{path.parent / rest}")
            continue
        target = Path(line) if Path(line).is_absolute() else path.parent / line
        if not target.exists():
            raise SourceError(f"{path}:{number}: {line}: no such file or folder")
        out.append(_as_source(target))
    return out


def expand_sources(items: Sequence[str]) -> list[str]:
    """The sources a batch's arguments name, in order, each once.

    Parameters
    ----------
    items
        Each one of:

        - ``bag:PATH[:TOPIC]`` or a stream URL: one source;
        - a text file (``.txt``, ``.list``, ``.lst``): the sources it lists,
          one a line (blank lines and ``#`` comments skipped; relative paths
          are from the file's folder);
        - a folder: each video, ``.bag`` file and ROS 2 bag folder in it, in
          natural order; a folder with none but with images is one source
          (an image sequence);
        - a glob pattern (``*``, ``?``, ``[``; ``**`` recurses): each match
          as above (files, bags, folders);
        - any other file: one source (a ``.bag`` file is read as a bag).

    Returns
    -------
    list of str
        Source strings for :func:`pipetrack.io.open_source`.

    Raises
    ------
    SourceError
        If an item names nothing (no such path, a pattern matching nothing,
        a folder with nothing to analyse).
    """
    out: list[str] = []
    for item in items:
        text = os.fspath(item)
        if text.startswith("bag:") or "://" in text:
            found = [text]
        else:
            path = Path(text)
            if path.is_dir():
                found = [_as_source(path)] if _is_ros2_bag(path) else _from_folder(path)
            elif path.is_file():
                found = (
                    _from_list(path)
                    if path.suffix.lower() in LIST_EXTENSIONS
                    else [_as_source(path)]
                )
            elif set("*?[") & set(text):
                matches = natural_sorted(Path(p) for p in glob.glob(text, recursive=True))
                if not matches:
                    raise SourceError(f"{text}: the pattern matches nothing")
                found = [_as_source(p) for p in matches]
            else:
                raise SourceError(f"{text}: no such file or folder")
        for source in found:
            if source not in out:
                out.append(source)
    if not out:
        raise SourceError("batch: no source given")
    return out


def _base_name(source: str) -> str:
    text = source[4:] if source.startswith("bag:") else source
    if "://" in text:
        text = text.split("://", 1)[1]
    path, _, topic = text.partition(":") if source.startswith("bag:") else (text, "", "")
    stem = Path(path.rstrip("/")).name
    suffix = Path(stem).suffix
    if suffix.lower() in VIDEO_EXTENSIONS | BAG_EXTENSIONS:
        stem = stem[: -len(suffix)]
    if topic:
        stem += "_" + topic.strip("/")
    return re.sub(r"[^A-Za-z0-9._-]+", "_", stem).strip("._") or "source"


def assign_names(sources: Sequence[str], known: dict[str, str] | None = None) -> dict[str, str]:
    """A file name for every source: its name without extension, made unique.

    Parameters
    ----------
    sources
        The batch's sources.
    known
        Names given by an earlier run (kept).

    Returns
    -------
    dict
        Source -> name (``dive3``, ``dive3-2`` for a second ``dive3``, ...).
    """
    names = dict(known or {})
    taken = set(names.values())
    for source in sources:
        if source in names:
            continue
        base = _base_name(source)
        name, k = base, 1
        while name in taken:
            k += 1
            name = f"{base}-{k}"
        names[source] = name
        taken.add(name)
    return names


# -- one source ------------------------------------------------------------------
def _write_json(path: Path, data: Any) -> None:
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(partial, path)


def _files(task: BatchTask) -> dict[str, Path]:
    out = Path(task.out_dir)
    ext = "csv" if task.options.fmt == "csv" else "jsonl"
    return {
        "records": out / f"{task.name}.{ext}",
        "summary": out / f"{task.name}.summary.json",
        "done": out / f"{task.name}.done.json",
        "error": out / f"{task.name}.error.json",
    }


def _finished(task: BatchTask) -> SourceOutcome | None:
    """The outcome an earlier run recorded, if the source is finished."""
    files = _files(task)
    try:
        marker = json.loads(files["done"].read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(marker, dict) or marker.get("source") != task.source:
        return None
    known = {k: marker[k] for k in SourceOutcome.__dataclass_fields__ if k in marker}
    known.update(state="skipped", source=task.source, name=task.name)
    return SourceOutcome(**known)


def run_batch_task(task: BatchTask) -> SourceOutcome:
    """Analyse one source into its files (the unit of work a worker runs).

    Never raises for a source that cannot be analysed: the error is
    recorded in ``NAME.error.json`` and returned (``state="failed"``).
    Running a task twice (a retried task, a re-run) writes the same files.

    Parameters
    ----------
    task
        The source and where its results go.

    Returns
    -------
    SourceOutcome
    """
    from pipetrack.analysis.output import ResultWriter
    from pipetrack.analysis.run import analyze
    from pipetrack.analysis.summary import write_summary

    files = _files(task)
    opts = task.options
    partial = files["records"].with_name(f".{files['records'].name}.partial")
    start = time.perf_counter()
    try:
        run = analyze(
            task.source,
            fis=opts.fis,
            band=opts.band,
            polarity=opts.polarity,  # type: ignore[arg-type]  # checked by analyze
            memory=opts.memory,
            segments=opts.segments,
            vision=opts.vision,
            fps=opts.fps,
            max_frames=opts.max_frames,
            duration_s=opts.duration_s,
        )
        with run:
            writer = ResultWriter(records=partial, fmt=opts.fmt)  # type: ignore[arg-type]
            try:
                for result in run:
                    writer.write(result)
            finally:
                writer.close()
        summary = run.summary
        if summary.stopped_by.startswith("error"):
            raise PipetrackError(summary.stopped_by)
        os.replace(partial, files["records"])
        write_summary(summary, files["summary"])
    except (PipetrackError, OSError, ValueError, RuntimeError) as exc:
        with contextlib.suppress(OSError):
            partial.unlink()
        error = f"{task.source}: {exc}" if task.source not in str(exc) else str(exc)
        outcome = SourceOutcome(
            task.source,
            task.name,
            "failed",
            wall_time_s=time.perf_counter() - start,
            error=error,
            files={"error": str(files["error"])},
        )
        _write_json(files["error"], outcome.to_dict())
        return outcome
    outcome = SourceOutcome(
        task.source,
        task.name,
        "done",
        records=summary.records,
        frames_found=summary.frames_found,
        frames_low_confidence=summary.frames_low_confidence,
        frames_lost=summary.frames_lost,
        frames_failed=summary.frames_failed,
        wall_time_s=time.perf_counter() - start,
        files={k: str(files[k]) for k in ("records", "summary", "done")},
    )
    with contextlib.suppress(OSError):
        files["error"].unlink()
    _write_json(files["done"], outcome.to_dict())  # last: the source is finished
    return outcome


# -- the batch ---------------------------------------------------------------------
def _load_manifest(out: Path) -> dict[str, str]:
    path = out / MANIFEST_NAME
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        names = data["names"]
        if not isinstance(names, dict):
            raise TypeError("names is not an object")
        return {str(k): str(v) for k, v in names.items()}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(
            f"{path}: not a batch manifest ({exc}); remove it or choose another --batch folder"
        ) from None


def _combined(outcomes: Sequence[SourceOutcome]) -> dict[str, Any]:
    def total(key: str) -> int:
        return sum(int(getattr(o, key)) for o in outcomes)

    return {
        "sources": len(outcomes),
        "sources_finished": sum(o.state in ("done", "skipped") for o in outcomes),
        "sources_failed": sum(o.state == "failed" for o in outcomes),
        "sources_skipped": sum(o.state == "skipped" for o in outcomes),
        "records": total("records"),
        "frames_found": total("frames_found"),
        "frames_low_confidence": total("frames_low_confidence"),
        "frames_lost": total("frames_lost"),
        "frames_failed": total("frames_failed"),
        "per_source": [o.to_dict() for o in outcomes],
    }


def run_batch(
    sources: Sequence[str],
    out_dir: str | os.PathLike[str],
    *,
    options: BatchOptions | None = None,
    executor: _Executor | None = None,
    on_outcome: Callable[[SourceOutcome], None] | None = None,
) -> BatchOutcome:
    """Analyse every source into ``out_dir``, skipping the finished ones.

    Parameters
    ----------
    sources
        Source strings (:func:`expand_sources`).
    out_dir
        The batch folder (created).
    options
        The analysis options (default :class:`BatchOptions`).
    executor
        Runs the tasks through ``map`` (results in order); ``None`` runs
        them here, one after another.
    on_outcome
        Called with each source's outcome as it is known, in order.

    Returns
    -------
    BatchOutcome
        Also written to ``out_dir/batch.summary.json``.

    Raises
    ------
    OutputError
        If the folder cannot be created.
    """
    opts = options or BatchOptions()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot be created ({exc.strerror or exc})") from None
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: is a file, expected a folder for the batch")
    names = assign_names(sources, _load_manifest(out))
    _write_json(out / MANIFEST_NAME, {"names": names})
    tasks = [BatchTask(s, names[s], str(out), opts) for s in sources]
    outcomes: dict[int, SourceOutcome] = {}
    todo: list[tuple[int, BatchTask]] = []
    for k, task in enumerate(tasks):
        earlier = _finished(task)
        if earlier is None:
            todo.append((k, task))
        else:
            outcomes[k] = earlier
    notify = on_outcome or (lambda _o: None)
    for k in sorted(outcomes):
        notify(outcomes[k])
    results: Iterable[SourceOutcome]
    if executor is None:
        results = (run_batch_task(t) for _, t in todo)
    else:
        results = executor.map(run_batch_task, [t for _, t in todo])
    for (k, _), outcome in zip(todo, results, strict=True):
        outcomes[k] = outcome
        notify(outcome)
    ordered = tuple(outcomes[k] for k in range(len(tasks)))
    summary_path = out / COMBINED_NAME
    _write_json(summary_path, _combined(ordered))
    return BatchOutcome(ordered, summary_path)
