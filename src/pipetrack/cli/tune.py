"""``pipetrack tune``: tune a fuzzy steering system by simulation or from demonstrations.

See ``docs/cli/tune.md``. Heavy modules are imported inside the command.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Any

import click

__all__ = ["tune"]


def _command_line() -> str:
    args = (
        sys.argv[1:] if sys.argv and Path(sys.argv[0]).name in ("pipetrack", "__main__.py") else []
    )
    return "pipetrack " + " ".join(shlex.quote(a) for a in args) if args else "pipetrack tune"


@click.command(name="tune")
@click.option(
    "--suite",
    "suite",
    default="train",
    show_default=True,
    metavar="NAME|FILE",
    help="Training suite: a named suite (paper, tiny, small, train, builtin) or a "
    "suite TOML file. With --expert, the suite the fitted system is flown on.",
)
@click.option(
    "--fis",
    "fis",
    default=None,
    metavar="FILE",
    help="Base system (.fis/.fcl/.fll); default: the shipped paper.fis.",
)
@click.option(
    "--budget",
    type=click.IntRange(min=0),
    default=40,
    show_default=True,
    help="CMA-ES generations (a resumed run counts those already done).",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes (default: every CPU of this machine; 1 = no pool).",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=1,
    show_default=True,
    help="Seed of CMA-ES (missions use their scenarios' own seeds).",
)
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Output folder (default: pipetrack-out/tune/<suite>).",
)
@click.option("--resume", is_flag=True, help="Continue the run checkpointed in --out.")
@click.option(
    "--expert",
    "expert",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    metavar="CSV",
    help="Fit to these demonstrations (docs/tuning.md gives the CSV format).",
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
@click.option(
    "--expert-noise",
    type=click.FloatRange(min=0.0),
    default=6.0,
    show_default=True,
    help="Degrees of perturbation of the expert's executed set points (--record-expert, "
    "--init expert); the labels stay clean, so the demonstrations show recoveries.",
)
@click.option(
    "--init",
    "init",
    type=click.Choice(["expert", "base"]),
    default="expert",
    show_default=True,
    help="Closed-loop start: fit the base to the geometric expert on --suite first "
    "(expert), or start from the base itself.",
)
@click.option(
    "--init-budget",
    type=click.IntRange(min=0),
    default=600,
    show_default=True,
    help="Generations of the --init expert fit (cheap: no missions).",
)
@click.option(
    "--dagger",
    "dagger_rounds",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Rounds of DAgger after the --init expert fit: the expert labels the images the "
    "fit itself sees on --suite, and the base is fitted again to all rows.",
)
@click.option(
    "--huber-deg",
    type=click.FloatRange(min=0.0),
    default=5.0,
    show_default=True,
    help="Threshold (deg) of the Huber loss of fits to demonstrations (--init expert, "
    "--expert); 0 = squared error.",
)
@click.option(
    "--output-margin",
    "output_margin",
    type=click.FloatRange(min=0.0),
    default=0.0,
    show_default=True,
    metavar="DEG",
    help="Widen the base's output universe by DEG on both sides before tuning (the set "
    "point is the output clipped into [0, 180]), so the centroid can reach the ends.",
)
@click.option(
    "--selection",
    default="auto",
    show_default=True,
    metavar="auto|none|NAME|FILE",
    help="Selection suite of the closed loop: the result is the generation best with the "
    "lowest cost on it (early stopping). auto = the one --suite names (train: train-select).",
)
@click.option(
    "--validation",
    default=None,
    metavar="NAME|FILE",
    help="Held-out validation suite (default: the training suite's, e.g. holdout).",
)
@click.option(
    "--rule-weights/--no-rule-weights",
    default=True,
    show_default=True,
    help="Also tune the rule weights (the rules themselves never change).",
)
@click.option(
    "--rule-consequents",
    is_flag=True,
    help="Also tune which output term each rule concludes (changes the rule structure, "
    "which tuning otherwise never does).",
)
@click.option(
    "--symmetry",
    type=click.Choice(["auto", "mirror", "none"]),
    default="auto",
    show_default=True,
    help="Keep the system mirror-symmetric (auto: if the base is).",
)
@click.option(
    "--variables",
    default=None,
    metavar="NAMES",
    help="Comma-separated variables to tune (default: every input and output).",
)
@click.option(
    "--popsize",
    type=click.IntRange(min=2),
    default=None,
    help="CMA-ES population (default: 4 + 3 ln(parameters)).",
)
@click.option(
    "--sigma0",
    type=click.FloatRange(min=0.0, max=1.0, min_open=True),
    default=0.02,
    show_default=True,
    help="Initial CMA-ES step of the closed loop, in units of each parameter's range "
    "(small: it refines the expert fit; ~0.2 with --init base).",
)
@click.option(
    "--init-sigma0",
    type=click.FloatRange(min=0.0, max=1.0, min_open=True),
    default=0.2,
    show_default=True,
    help="Initial CMA-ES step of the --init expert fit.",
)
@click.option(
    "--no-validate",
    is_flag=True,
    help="Skip the before/after flights on the training and validation suites.",
)
def tune(
    suite: str,
    fis: str | None,
    budget: int,
    workers: int | None,
    seed: int,
    out: Path | None,
    resume: bool,
    expert: Path | None,
    record: Path | None,
    expert_noise: float,
    init: str,
    init_budget: int,
    dagger_rounds: int,
    huber_deg: float,
    output_margin: float,
    selection: str,
    validation: str | None,
    rule_weights: bool,
    rule_consequents: bool,
    symmetry: str,
    variables: str | None,
    popsize: int | None,
    sigma0: float,
    init_sigma0: float,
    no_validate: bool,
) -> None:
    """Tune a fuzzy steering system by simulation or from demonstrations.

    Closed loop (default): CMA-ES minimises the documented cost of flying
    every scenario of --suite; each generation's missions run in parallel.
    With --expert CSV it fits the system to demonstrated set points instead.
    A checkpoint and best.fis are written after every generation; Ctrl-C keeps
    them and --resume continues to the same result. Writes tuned.fis,
    report.json, report.md and convergence.png under --out.
    """
    from rich.console import Console

    from pipetrack.tuning.suites import resolve_suite

    console = Console(stderr=False)
    train = resolve_suite(suite)
    out_dir = out if out is not None else Path("pipetrack-out") / "tune" / train.name
    command = _command_line()
    if record is not None:
        _record(console, train, record, expert_noise, seed, workers, command)
        return
    from pipetrack.tuning.parameters import SymmetryMode
    from pipetrack.tuning.session import SessionOptions

    sym: SymmetryMode = symmetry  # type: ignore[assignment]
    options = SessionOptions(
        suite=suite,
        fis=fis,
        budget=budget,
        seed=seed,
        workers=workers,
        out_dir=out_dir,
        resume=resume,
        expert_csv=expert,
        validation=validation,
        variables=tuple(v.strip() for v in variables.split(",") if v.strip())
        if variables
        else None,
        rule_weights=rule_weights,
        rule_consequents=rule_consequents,
        symmetry=sym,
        popsize=popsize,
        sigma0=sigma0,
        init="base" if init == "base" else "expert",
        init_budget=init_budget,
        init_sigma0=init_sigma0,
        expert_noise_deg=expert_noise,
        dagger_rounds=dagger_rounds,
        huber_deg=huber_deg if huber_deg > 0 else None,
        output_margin_deg=output_margin,
        selection=selection,
        validate=not no_validate,
        command=command,
    )
    outcome = _run_with_progress(console, options, budget)
    result = outcome.result
    if result.interrupted:
        console.print(
            f"[yellow]interrupted[/] after generation {result.generations}: the best system so "
            f"far (cost {result.cost:.4g}) is in {outcome.paths['best']}; continue with --resume"
        )
        click.get_current_context().exit(130)
    _print_outcome(console, outcome)


def _run_with_progress(console: Any, options: Any, budget: int) -> Any:
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from pipetrack.tuning.session import run_session

    progress = Progress(
        TextColumn("[bold]generation {task.completed:.0f}/{task.total:.0f}"),
        BarColumn(),
        TextColumn("best cost {task.fields[best]}"),
        TextColumn("elapsed"),
        TimeElapsedColumn(),
        TextColumn("remaining"),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    )
    status: dict[str, Any] = {"stage": None}

    with progress:
        task = progress.add_task("tuning", total=max(budget, 1), best="-")

        def on_generation(record: Any) -> None:
            progress.update(task, completed=record.generation, best=f"{record.best_so_far:.4g}")

        def on_stage(message: str) -> None:
            if message != "tuning":
                progress.console.print(f"[dim]{message}[/]")
            status["stage"] = message

        return run_session(options, on_generation=on_generation, on_stage=on_stage)


def _print_outcome(console: Any, outcome: Any) -> None:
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
        if key in outcome.paths:
            console.print(f"{key:>10}: {outcome.paths[key]}")


def _record(
    console: Any,
    train: Any,
    path: Path,
    noise_deg: float,
    seed: int,
    workers: int | None,
    command: str,
) -> None:
    from pipetrack.tuning.executor import make_executor
    from pipetrack.tuning.expert import record_expert, write_demonstrations
    from pipetrack.tuning.report import suite_figures

    ex = make_executor(workers)
    try:
        with console.status(
            f"flying the geometric expert through {train.name} ({len(train)} missions)"
        ):
            rec = record_expert(train, noise_deg=noise_deg, seed=seed, executor=ex)
    finally:
        shutdown = getattr(ex, "shutdown", None)
        if shutdown is not None:
            shutdown(wait=True)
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
