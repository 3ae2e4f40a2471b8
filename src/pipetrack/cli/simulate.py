"""``pipetrack simulate``: fly one mission in the simulator.

Prints the paper's table (Tables 1-2: step, pipeline x, vehicle x, drift,
percentage of drift), and writes the path plot, the per-step CSV and the
summary JSON under ``--out``. Heavy modules are imported inside the
command so ``pipetrack --help`` stays fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import click

from pipetrack.cli._vision_options import scenario_with_vision_set, vision_set_option
from pipetrack.errors import ConfigError, ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import MissionResult, Scenario

__all__ = ["parse_set_option", "resolve_fis", "resolve_scenario", "simulate"]


def resolve_scenario(value: str, *, overrides: tuple[str, ...] = ()) -> Scenario:
    """A built-in name or a path to a scenario TOML file, with ``--set`` overrides.

    Errors name the file (``<builtin NAME>`` for a built-in; ``FILE with
    --set`` for a value an override gave) and the key.
    """
    from pipetrack.sim import BUILTIN_SCENARIOS, HARD_SCENARIOS, builtin_scenario, load_scenario

    if value in BUILTIN_SCENARIOS + HARD_SCENARIOS:
        scenario, source = builtin_scenario(value), f"<builtin {value}>"
    else:
        path = Path(value)
        if not (path.suffix.lower() == ".toml" or path.exists()):
            names = ", ".join(BUILTIN_SCENARIOS + HARD_SCENARIOS)
            raise ScenarioError(
                f"--scenario: expected a built-in ({names}) or a .toml file, got {value!r}"
            )
        scenario, source = load_scenario(path), str(path)
    if overrides:
        scenario = scenario.updated(parse_set_option(overrides), source=f"{source} with --set")
    return scenario


def resolve_fis(value: str | None) -> str | Path | None:
    """``None``, a shipped system's name (``paper``, ``paper_tuned``, ``direct``) or a file."""
    from pipetrack.steering.fis import SHIPPED_SYSTEMS

    if value is None or value in SHIPPED_SYSTEMS:
        return value
    path = Path(value)
    if not path.is_file():
        raise ConfigError(
            f"--fis: expected {', '.join(SHIPPED_SYSTEMS)} or a .fis, .fcl or .fll file, "
            f"got {value!r}: no such file"
        )
    return path


def parse_set_option(items: tuple[str, ...]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs; values are read as TOML values, else as strings."""
    import tomllib

    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set: expected KEY=VALUE, e.g. camera.width_px=320, got {item!r}")
        try:
            value: Any = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        out[key.strip()] = value
    return out


def paper_table(result: MissionResult, *, title: str | None = None) -> Any:
    """The rich table of a mission in the format of the paper's Tables 1-2."""
    from rich.table import Table

    tol = result.spec.envelope.tolerance_cm
    table = Table(title=title or f"{result.scenario} with {Path(result.fis).name}")
    table.add_column("step", justify="right")
    table.add_column("pipeline x (cm)", justify="right")
    table.add_column("vehicle x (cm)", justify="right")
    table.add_column("drift (cm)", justify="right")
    table.add_column("drift (%)", justify="right")
    for step, px, vx, drift, pct in result.table_rows():
        style = "" if pct <= 100.0 or pct != pct else "red"
        table.add_row(
            str(step),
            "-" if px != px else f"{px:.1f}",
            f"{vx:.1f}",
            "-" if drift != drift else f"{drift:+.1f}",
            "-" if pct != pct else f"{pct:.1f}",
            style=style,
        )
    table.caption = (
        f"drift = vehicle x - pipeline x; 100 % = {tol:g} cm; "
        "- = the pipe does not cross the step's row"
    )
    return table


def summary_lines(result: MissionResult) -> list[str]:
    """A few lines of headline figures."""
    s = result.summary.to_dict()

    def f(v: Any, unit: str = "") -> str:
        return "n/a" if v is None else f"{v:.2f}{unit}"

    return [
        f"stop: {s['stop_reason']} after {s['n_steps']} steps, {s['n_images']} image(s)"
        f" ({s['schedule']} schedule"
        + ("" if s["oracle"] == "off" else f"; oracle: {s['oracle']}, not perception")
        + ")",
        f"max |drift| {f(s['max_abs_drift_cm'], ' cm')}, mean |drift| "
        f"{f(s['mean_abs_drift_cm'], ' cm')}, RMS cross-track {f(s['rms_cross_track_cm'], ' cm')}",
        f"within +-{s['tolerance_cm']:g} cm at every step: "
        f"{'yes' if s['within_tolerance'] else 'no'}"
        f"; lost events: {s['lost_events']}",
        f"decision (perceive + decide) median {f(s['decision_ms_median'], ' ms')} per image "
        f"vs the paper's ~60 s: {f(s['speedup_vs_paper'])}x faster",
    ]


@click.command("simulate")
@click.option(
    "--scenario",
    "scenario_name",
    default="paper",
    show_default=True,
    metavar="NAME|FILE",
    help="A built-in scenario (paper, straight, bend, s-curve, gap, turbid, dim; the harder "
    "fouled, oblique, seagrass, diver) or a TOML file.",
)
@click.option(
    "--fis",
    "fis_value",
    default=None,
    metavar="FILE",
    help="Steering system (.fis/.fcl/.fll), or 'paper' / 'paper_tuned' / 'direct' (the "
    "non-fuzzy baseline). Default: the tuned paper_tuned.fis; 'paper' reproduces Table 1.",
)
@click.option(
    "--seed", type=int, default=None, help="Seed, an integer >= 0 (default: the scenario's)."
)
@click.option(
    "--schedule",
    type=click.Choice(["paper", "pipelined"]),
    default=None,
    help="Capture schedule (default: the scenario's).",
)
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a scenario value, e.g. --set camera.width_px=320 (repeatable).",
)
@vision_set_option
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Output folder (default: pipetrack-out/simulate/<scenario>).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary JSON on stdout only.")
@click.option("--animate", is_flag=True, help="Also write mission.mp4 (camera view + map).")
@click.option("--no-plot", is_flag=True, help="Do not write the path plot.")
@click.option(
    "--mcap",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    metavar="FILE.mcap",
    help="Also write an MCAP file for Foxglove: camera, overlay, planned paths, status, "
    "the vehicle's and the pipe's paths (ROS 2 messages; needs pipetrack[ros]).",
)
@click.option(
    "--oracle",
    type=click.Choice(["off", "positions", "full"]),
    default="off",
    show_default=True,
    help="Fly with the true pipe in place of perception's positions ('positions') or "
    "positions and visibility ('full'), to tell perception's errors from steering's.",
)
def simulate(
    scenario_name: str,
    fis_value: str | None,
    seed: int | None,
    schedule: str | None,
    overrides: tuple[str, ...],
    vision_set: tuple[str, ...],
    out_dir: Path | None,
    as_json: bool,
    animate: bool,
    no_plot: bool,
    mcap: Path | None,
    oracle: str,
) -> None:
    """Run a tracking mission in the simulator and report it like the paper.

    Prints the table of the paper's Tables 1-2 (step, pipeline x, vehicle x,
    drift, percentage of the 8 cm tolerance) and writes path.png (Figs. 9-10),
    steps.csv and summary.json under --out; --animate adds mission.mp4.
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from pipetrack.sim import run_mission
    from pipetrack.sim.scenario import as_seed

    # every check on the input before anything is flown or written
    scenario = resolve_scenario(scenario_name, overrides=overrides)
    if vision_set:
        scenario = scenario_with_vision_set(scenario, vision_set)
    if seed is not None:
        seed = as_seed(seed, name="--seed")
    fis = resolve_fis(fis_value)
    folder = out_dir if out_dir is not None else Path("pipetrack-out", "simulate", scenario.name)
    err = Console(stderr=True)
    expected_long = scenario.mission.max_images is None or scenario.mission.max_images > 2
    sched = cast('Literal["paper", "pipelined"] | None', schedule)
    mode = cast('Literal["off", "positions", "full"]', oracle)
    if mcap is not None:
        from pipetrack.io.writers import check_output_file

        check_output_file(mcap)  # a bad --mcap fails now, not after the flight
    record_images = animate or mcap is not None
    if expected_long and not as_json:
        with Progress(
            TextColumn("[bold]simulating[/bold] {task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} steps"),
            TimeElapsedColumn(),
            console=err,
            transient=True,
        ) as bar:
            # the world (seabed texture, pipe meshes) is built before the first step
            task = bar.add_task(f"{scenario.name} (building the world)", total=None)

            def tick(done: int, total: int) -> None:
                bar.update(task, completed=done, total=total, description=scenario.name)

            result = run_mission(
                scenario,
                fis=fis,
                seed=seed,
                schedule=sched,
                record_images=record_images,
                progress=tick,
                oracle=mode,
            )
    else:
        result = run_mission(
            scenario,
            fis=fis,
            seed=seed,
            schedule=sched,
            record_images=record_images,
            oracle=mode,
        )
    written = result.write(folder, plot=not no_plot)
    if animate:
        from pipetrack.sim.animate import write_video

        written["video"] = write_video(result, folder / "mission.mp4")
    if mcap is not None:
        from pipetrack.foxglove import write_mission_mcap

        written["mcap"] = write_mission_mcap(result, mcap)
    if as_json:
        click.echo(result.to_json())
        return
    out = Console()
    out.print(paper_table(result))
    for line in summary_lines(result):
        out.print(line)
    for kind, path in written.items():
        out.print(f"{kind}: {path}")
