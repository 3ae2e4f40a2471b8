"""``pipetrack demo`` (``make demo``): the paper's experiment end to end.

1. The ``paper`` scenario (the layout of Tables 1-2) with the shipped
   untuned ``paper.fis`` and the tuned ``paper_tuned.fis``, printed side by
   side like Tables 1 and 2 and plotted like Figs. 9 and 10. Both are named
   explicitly: the paper's experiment is the comparison, so the demo does
   not depend on which system is the default (the tuned one, elsewhere).
2. The harder built-in scenarios with the same two systems, in one summary
   table.
3. Plots and JSON under ``pipetrack-out/demo/`` and a short list of where
   to look.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import click

__all__ = ["demo"]

HARDER = ("straight", "bend", "s-curve", "gap", "turbid", "dim")


def _fmt(v: Any, nd: int = 1) -> str:
    return "-" if v is None or v != v else f"{v:.{nd}f}"


@click.command("demo")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("pipetrack-out", "demo"),
    show_default=True,
    help="Output folder.",
)
@click.option(
    "--scenarios",
    "names",
    default=",".join(HARDER),
    show_default=True,
    help="Comma-separated built-in scenarios for the summary table ('' for none).",
)
@click.option(
    "--closed-loop",
    "closed_loop",
    default=None,
    metavar="SCENARIO",
    help="Also run SCENARIO in closed loop through MAVLink and MJPEG on loopback "
    "(pipetrack vehicle-sim --follow; about 20 s of motion, 35 s in all).",
)
def demo(out_dir: Path, names: str, closed_loop: str | None) -> None:
    """Run the paper's experiment end to end and show where to look.

    The paper scenario with the untuned paper.fis and the tuned paper_tuned.fis
    side by side like Tables 1 and 2, then harder built-in scenarios in a
    summary table; plots and JSON go under --out.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rich.console import Console
    from rich.table import Table

    from pipetrack.errors import ScenarioError
    from pipetrack.plots.mission import plot_missions
    from pipetrack.sim import BUILTIN_SCENARIOS, World, builtin_scenario, run_mission
    from pipetrack.steering import PAPER_FIS, PAPER_TUNED_FIS

    start = time.perf_counter()
    console = Console()
    out_dir.mkdir(parents=True, exist_ok=True)
    systems: list[tuple[str, Path]] = [("untuned", PAPER_FIS), ("tuned", PAPER_TUNED_FIS)]
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    for n in wanted:
        if n not in BUILTIN_SCENARIOS:
            raise ScenarioError(
                f"--scenarios: {n!r} is not a built-in; "
                f"expected any of {', '.join(BUILTIN_SCENARIOS)}"
            )

    # 1. the paper's experiment
    paper = builtin_scenario("paper")
    world = World.from_scenario(paper)
    paper_results = [run_mission(paper, fis=path, world=world) for _, path in systems]
    table = Table(title="The paper's experiment (Tables 1-2 layout): x in cm")
    table.add_column("step", justify="right")
    table.add_column("pipeline x", justify="right")
    for label, _ in systems:
        table.add_column(f"{label} x", justify="right")
        table.add_column("drift", justify="right")
        table.add_column("%", justify="right")
    rows = [r.table_rows() for r in paper_results]
    for i in range(len(rows[0])):
        cells = [str(rows[0][i][0]), _fmt(rows[0][i][1])]
        for res_rows in rows:
            _, _, vx, drift, pct = res_rows[i]
            mark = "" if pct <= 100 else " !"
            cells += [_fmt(vx), f"{drift:+.1f}", f"{pct:.1f}{mark}"]
        table.add_row(*cells)
    table.caption = (
        "paper, Table 1 (untuned): 75.7 78.3 73.3 71.7 69.5, worst +22.0 cm (275 %); "
        "Table 2 (tuned): 85.9 88.1 68.5 57.4 55.2, worst +7.7 cm (96 %)"
    )
    console.print(table)
    fig = plot_missions(
        paper_results,
        titles=[
            f"paper scenario, {label}: max |drift| {_fmt(r.summary['max_abs_drift_cm'])} cm"
            for (label, _), r in zip(systems, paper_results, strict=True)
        ],
    )
    fig.savefig(out_dir / "paper.png", dpi=120)
    plt.close(fig)

    # 2. harder scenarios
    summary: dict[str, Any] = {
        "paper": {label: r.to_dict() for (label, _), r in zip(systems, paper_results, strict=True)}
    }
    harder = Table(title="Harder built-in scenarios")
    for col in (
        "scenario",
        "FIS",
        "steps",
        "max |drift| cm",
        "RMS xt cm",
        "in tol",
        "lost",
        "ms/img",
    ):
        harder.add_column(col, justify="left" if col in ("scenario", "FIS") else "right")
    for name in wanted:
        sc = builtin_scenario(name)
        w = World.from_scenario(sc)
        results = [run_mission(sc, fis=path, world=w) for _, path in systems]
        summary[name] = {}
        for (label, _), r in zip(systems, results, strict=True):
            s = r.to_dict()
            summary[name][label] = s
            harder.add_row(
                name,
                label,
                str(s["n_steps"]),
                _fmt(s["max_abs_drift_cm"]),
                _fmt(s["rms_cross_track_cm"]),
                "yes" if s["within_tolerance"] else "no",
                str(s["lost_events"]),
                _fmt(s["decision_ms_median"], 2),
            )
        fig = plot_missions(results, titles=None)
        fig.savefig(out_dir / f"{name}.png", dpi=110)
        plt.close(fig)
    if wanted:
        console.print(harder)
    (out_dir / "summary.json").write_text(
        json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )

    elapsed = time.perf_counter() - start
    console.print(f"\n[bold]Where to look[/bold] (finished in {elapsed:.1f} s):")
    console.print(
        f"  {out_dir / 'paper.png'}: the paper's Figs. 9-10, path vs pipeline and the +-8 cm band"
    )
    if wanted:
        console.print(f"  {out_dir}/<scenario>.png: each harder scenario, one panel per system")
    console.print(f"  {out_dir / 'summary.json'}: every figure above, per step")
    if closed_loop is not None:
        _closed_loop(closed_loop, out_dir / "closed-loop", console)
    console.print(
        "  next: `pipetrack simulate --scenario bend --animate` for a video, "
        "`pipetrack simulate --help` for options"
    )


def _closed_loop(name: str, out_dir: Path, console: Any) -> None:
    """``pipetrack vehicle-sim --follow`` on loopback ports of its own choosing."""
    import subprocess
    import sys

    from pipetrack.errors import PipetrackRuntimeError

    console.print(f"\n[bold]Closed loop through MAVLink[/bold]: {name} (vehicle-sim --follow)")
    command = [
        sys.executable, "-m", "pipetrack", "vehicle-sim", "--scenario", name, "--follow",
        "--mavlink", "udpin:127.0.0.1:0", "--camera", "http://127.0.0.1:0/",
        "--out", str(out_dir),
    ]  # fmt: skip
    if subprocess.call(command) != 0:
        raise PipetrackRuntimeError(f"demo: the closed loop on {name} failed")
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    console.print(
        f"  max |drift| {_fmt(summary['max_abs_drift_cm'], 2)} cm over {summary['distance_m']} m "
        f"({summary['stop_reason']}); {out_dir / 'closed_loop.png'}"
    )
