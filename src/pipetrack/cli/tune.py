"""``pipetrack tune``: tune a fuzzy steering system by simulation or from demonstrations.

See ``docs/cli/tune.md``. The options are made from
:class:`~pipetrack.tuning.session.SessionOptions` (defaults and help written
once, there; :data:`SPELLINGS` says how each is spelled) when the command
first parses or shows its help; heavy modules are imported inside the command.
"""

from __future__ import annotations

import contextlib
import shlex
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from pipetrack.cli._dataclass_options import DataclassCommand, Spelling, field_values

__all__ = ["NOT_OPTIONS", "SPELLINGS", "tune"]


def _command_line() -> str:
    args = (
        sys.argv[1:] if sys.argv and Path(sys.argv[0]).name in ("pipetrack", "__main__.py") else []
    )
    return "pipetrack " + " ".join(shlex.quote(a) for a in args) if args else "pipetrack tune"


def _names(text: str | None) -> tuple[str, ...] | None:
    """``--variables a,b`` -> ``("a", "b")``; empty or unset -> None."""
    names = tuple(v.strip() for v in (text or "").split(",") if v.strip())
    return names or None


_STEP = click.FloatRange(min=0.0, max=1.0, min_open=True)

#: How each SessionOptions field is spelled on the command line. Defaults and help come
#: from SessionOptions itself (its fields and docstring); only parsing is said here.
SPELLINGS: dict[str, Spelling] = {
    "suite": Spelling(metavar="NAME|FILE"),
    "fis": Spelling(metavar="FILE|paper|paper_tuned"),
    "budget": Spelling(type=click.IntRange(min=0)),
    "seed": Spelling(type=click.IntRange(min=0)),
    "workers": Spelling(type=click.IntRange(min=1)),
    "out_dir": Spelling(
        "--out",
        type=click.Path(file_okay=False, path_type=Path),
        default=None,
        note="Default: pipetrack-out/tune/<suite>.",
    ),
    "resume": Spelling(),
    "expert_csv": Spelling(
        "--expert", type=click.Path(exists=True, dir_okay=False, path_type=Path), metavar="CSV"
    ),
    "validation": Spelling(metavar="NAME|FILE"),
    "variables": Spelling(
        metavar="NAMES",
        to_field=_names,
        to_cli=lambda v: None if v is None else ",".join(v),
        note="Comma-separated.",
    ),
    "rule_weights": Spelling(),
    "rule_consequents": Spelling(),
    "symmetry": Spelling(),
    "popsize": Spelling(type=click.IntRange(min=2)),
    "sigma0": Spelling(type=_STEP),
    "init": Spelling(),
    "init_budget": Spelling(type=click.IntRange(min=0)),
    "init_sigma0": Spelling(type=_STEP),
    "expert_noise_deg": Spelling("--expert-noise", type=click.FloatRange(min=0.0)),
    "dagger_rounds": Spelling("--dagger", type=click.IntRange(min=0)),
    "huber_deg": Spelling(
        type=click.FloatRange(min=0.0),
        to_field=lambda v: v if v > 0 else None,
        to_cli=lambda v: 0.0 if v is None else v,
        note="0 = none.",
    ),
    "selection": Spelling(metavar="auto|none|NAME|FILE"),
    "output_margin_deg": Spelling(
        "--output-margin", type=click.FloatRange(min=0.0), metavar="DEG"
    ),
    "validate": Spelling("--no-validate"),
}

#: SessionOptions fields with no option, and why.
NOT_OPTIONS = {
    "weights": "the cost weights are the documented cost's (docs/tuning.md); not a CLI choice",
    "command": "the command records its own command line",
}


def _session_fields() -> tuple[type, dict[str, Spelling]]:
    """SessionOptions and its spellings (imported when the command parses or shows help)."""
    from pipetrack.tuning.options import SessionOptions

    return SessionOptions, SPELLINGS


@click.command(name="tune", cls=DataclassCommand, fields=_session_fields)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS|local:N",
    help="Fly the missions on a Dask cluster (tcp://HOST:8786) or on N local worker "
    "processes (local:N) instead of the process pool; same results. Needs "
    "pipetrack[distributed].",
)
@click.option(
    "--record-expert",
    "record",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    metavar="CSV",
    help="Fly the simulated geometric expert through --suite, write its "
    "demonstrations to CSV and stop.",
)
def tune(scheduler: str | None, record: Path | None, **values: Any) -> None:
    """Tune a fuzzy steering system by simulation or from demonstrations.

    Closed loop (default): CMA-ES minimises the documented cost of flying
    every scenario of --suite; each generation's missions run in parallel.
    With --expert CSV it fits the system to demonstrated set points instead.
    A checkpoint and best.fis are written after every generation; Ctrl-C or
    SIGTERM keeps them (exit 130 or 143) and --resume continues to the same
    result. Writes tuned.fis, report.json, report.md and convergence.png
    under --out.
    """
    from pipetrack._worker import one_thread_before_numpy

    # before numpy loads: this process drives the pool, its workers are the parallelism
    one_thread_before_numpy()
    from rich.console import Console

    from pipetrack.cli import Interrupted
    from pipetrack.tuning.executor import stop_helper_processes
    from pipetrack.tuning.suites import resolve_suite

    console = Console(stderr=False)
    workers = values["workers"]
    if scheduler is not None:
        from pipetrack.cluster import parse_scheduler
        from pipetrack.errors import ConfigError

        if workers is not None:
            raise ConfigError("--workers: not with --scheduler (the cluster has its own workers)")
        parse_scheduler(scheduler)  # a malformed value: exit 2 before anything runs
    train = resolve_suite(values["suite"])
    if values["out_dir"] is None:
        values["out_dir"] = Path("pipetrack-out") / "tune" / train.name
    command = _command_line()
    if record is not None:
        noise, seed = values["expert_noise_deg"], values["seed"]
        try:
            _record(console, train, record, noise, seed, workers, command, scheduler)
        finally:
            stop_helper_processes()
        return
    from pipetrack.tuning.options import SessionOptions

    options = SessionOptions(**field_values(SessionOptions, SPELLINGS, values), command=command)
    budget = options.budget
    progress = _TuneProgress(console, budget=budget, init_budget=options.init_budget)
    try:
        with _cluster(scheduler) as executor:
            outcome = progress.run(options, executor=executor)
    except KeyboardInterrupt:
        raise Interrupted(progress.interrupted_detail(options)) from None
    finally:
        # the pool is shut down: no forkserver or resource tracker may outlive the command
        stop_helper_processes()
    result = outcome.result
    if result.interrupted:
        raise Interrupted(
            f"after generation {result.generations} of {budget}: the best system so far "
            f"(cost {result.cost:.4g}) is in {outcome.paths['best']}; continue with --resume"
        )
    paths = {**outcome.paths, "plot": _plot(result, options.out_dir, train.name)}
    _print_outcome(console, outcome, paths)


def _plot(result: Any, out_dir: Path, suite: str) -> Path:
    """``convergence.png``: the session draws nothing, the command does."""
    from pipetrack.plots.tuning import save_convergence

    return save_convergence(
        result.history, out_dir / "convergence.png", title=f"Tuning on {suite}"
    )


class _TuneProgress:
    """The progress of a session: a bar per stage on a terminal, plain lines elsewhere.

    The expert warm start's fit shows "expert fit: iteration i/N" (with
    DAgger, once per fit), the closed loop "generation g/N"; the closed
    loop's bar appears only when it starts. Without a terminal (a log file,
    a batch job) every closed-loop generation and every tenth of a fit is one
    line on stdout.
    """

    def __init__(self, console: Any, *, budget: int, init_budget: int) -> None:
        self.console = console
        self.budget = budget
        self.init_budget = init_budget
        self.live = bool(console.is_terminal)
        self.last_generation: int | None = None
        self._progress: Any = None
        self._fit_task: Any = None
        self._gen_task: Any = None

    def run(self, options: Any, *, executor: Any = None) -> Any:
        """Run the session with this progress display (``executor``: see ``run_session``)."""
        from rich.progress import (
            BarColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        from pipetrack.tuning.session import run_session

        self._progress = Progress(
            TextColumn("[bold]{task.description} {task.completed:.0f}/{task.total:.0f}"),
            BarColumn(),
            TextColumn("{task.fields[what]} {task.fields[best]}"),
            TextColumn("elapsed"),
            TimeElapsedColumn(),
            TextColumn("remaining"),
            TimeRemainingColumn(),
            console=self.console,
            transient=False,
            disable=not self.live,
        )
        with self._progress:
            return run_session(
                options,
                executor=executor,
                on_generation=self.on_generation,
                on_fit_generation=self.on_fit_generation,
                on_stage=self.on_stage,
            )

    def _say(self, message: str) -> None:
        self._progress.console.print(message, highlight=False)

    def on_stage(self, message: str) -> None:
        """A stage starts: a line, and at "tuning" the closed loop's bar."""
        if message == "tuning":
            self._gen_task = self._progress.add_task(
                "generation", total=max(self.budget, 1), what="best cost", best="-"
            )
            return
        self._say(f"[dim]{message}[/]" if self.live else message)

    def on_fit_generation(self, record: Any) -> None:
        """One iteration of the expert warm start's fit (0 = a new fit begins)."""
        total = max(self.init_budget, 1)
        best = f"{record.best_so_far:.4g}"
        if record.generation == 0:
            if self._fit_task is not None:
                self._progress.remove_task(self._fit_task)
            self._fit_task = self._progress.add_task(
                "expert fit: iteration", total=total, what="cost", best=best
            )
        self._progress.update(self._fit_task, completed=record.generation, best=best)
        step = max(1, total // 10)
        if not self.live and (record.generation % step == 0 or record.generation == total):
            self._say(f"expert fit: iteration {record.generation}/{total}, cost {best}")

    def on_generation(self, record: Any) -> None:
        """One closed-loop generation done (and checkpointed)."""
        self.last_generation = record.generation
        best = f"{record.best_so_far:.4g}"
        if self._gen_task is not None:
            self._progress.update(self._gen_task, completed=record.generation, best=best)
        if not self.live:
            self._say(
                f"generation {record.generation}/{self.budget}: best cost {best}, "
                f"{record.elapsed_s:.0f} s"
            )

    def interrupted_detail(self, options: Any) -> str:
        """What a signal outside the closed loop's generations leaves, for the message."""
        if self.last_generation is None and not options.resume:
            return "before the first generation: nothing to resume; run the command again"
        done = "" if self.last_generation is None else f"after generation {self.last_generation}: "
        return (
            f"{done}the checkpoint of the last complete generation is in {options.out_dir}; "
            "continue with --resume"
        )


def _print_outcome(console: Any, outcome: Any, paths: dict[str, Path]) -> None:
    from rich.table import Table

    result = outcome.result
    console.print(
        f"tuned in {result.generations} generations ({result.evaluations} evaluations, "
        f"{result.elapsed_s:.0f} s, stopped: {result.stop_reason}); training cost "
        f"{result.initial_cost:.4g} -> {result.cost:.4g}"
    )
    report = outcome.report
    if report is not None and report.paper is not None:
        before, after = report.paper
        table = Table(title="The paper's experiment: Table 1 (untuned) and Table 2 (tuned)")
        for col in (
            "AUV path",
            "actual x (cm)",
            "untuned x",
            "drift",
            "%",
            "tuned x",
            "drift",
            "%",
        ):
            table.add_column(col, justify="right")
        rows_b = {r[0]: r for r in before.table}
        rows_a = {r[0]: r for r in after.table}
        for step in sorted(set(rows_b) | set(rows_a), reverse=True):
            b = rows_b.get(step)
            a = rows_a.get(step)
            ref = b if b is not None else a
            assert ref is not None
            table.add_row(
                str(step),
                f"{ref[1]:.1f}",
                *(
                    ("-", "-", "-")
                    if b is None
                    else (f"{b[2]:.1f}", f"{b[3]:+.1f}", f"{b[4]:.1f}")
                ),
                *(
                    ("-", "-", "-")
                    if a is None
                    else (f"{a[2]:.1f}", f"{a[3]:+.1f}", f"{a[4]:.1f}")
                ),
            )
        console.print(table)
    if report is not None:
        for role, rows in report.comparisons().items():
            fig = report.figures[role]["after"]
            table = Table(title=f"{role} suite {fig.suite} ({fig.missions} missions)")
            for col in ("figure", "untuned", "tuned", ""):
                table.add_column(col, justify="right" if col else "left")
            for c in rows:
                nd = (
                    0 if c.key in ("lost_events", "left_envelope") else 3 if c.key == "cost" else 1
                )
                style = {"better": "green", "worse": "red"}.get(c.verdict, "")
                table.add_row(
                    c.label,
                    f"{c.before:.{nd}f}",
                    f"{c.after:.{nd}f}",
                    f"[{style}]{c.verdict}[/]" if style else c.verdict,
                )
            console.print(table)
    for key in ("tuned", "json", "markdown", "plot", "best", "checkpoint"):
        if key in paths:
            console.print(f"{key:>10}: {paths[key]}")


def _record(
    console: Any,
    train: Any,
    path: Path,
    noise_deg: float,
    seed: int,
    workers: int | None,
    command: str,
    scheduler: str | None = None,
) -> None:
    from pipetrack.tuning.dagger import record_expert
    from pipetrack.tuning.demonstrations import write_demonstrations
    from pipetrack.tuning.executor import make_executor, shutdown_executor
    from pipetrack.tuning.report import suite_figures

    with _cluster(scheduler) as cluster:
        ex = make_executor(workers) if cluster is None else cluster
        abandon = True
        try:
            with console.status(
                f"flying the geometric expert through {train.name} ({len(train)} missions)"
            ):
                rec = record_expert(train, noise_deg=noise_deg, seed=seed, executor=ex)
            abandon = False
        finally:
            shutdown_executor(ex, abandon=abandon)
    fig = suite_figures(rec.scores, suite=train.name, system="geometric expert")
    write_demonstrations(
        path,
        rec.demos,
        comments=[
            f"command: {command}",
            f"geometric expert on suite {train.name} ({len(train)} missions, sha256 "
            f"{train.fingerprint()[:16]}), perturbation {noise_deg:g} deg, seed {seed}",
            f"expert's own tracking (perturbed): {fig.within_tolerance_pct:.1f} % of missions "
            f"within tolerance, mean worst-step error {fig.mean_max_error_cm:.1f} cm",
        ],
    )
    console.print(
        f"wrote {len(rec.demos)} demonstrations to {path} (expert within tolerance in "
        f"{fig.within_tolerance_pct:.1f} % of missions)"
    )


@contextlib.contextmanager
def _cluster(scheduler: str | None) -> Iterator[Any]:
    """``--scheduler``: a Dask executor for the block, else ``None`` (the process pool)."""
    if scheduler is None:
        yield None
        return
    from pipetrack.cluster import dask_executor

    with dask_executor(scheduler) as ex:
        yield ex
