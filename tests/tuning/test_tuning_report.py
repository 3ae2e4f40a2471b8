"""Reports: figures by hand, verdicts, the paper's table format, JSON without NaN, the plot."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from pipetrack.tuning.cmaes import GenerationRecord
from pipetrack.tuning.cost import MissionScore
from pipetrack.tuning.report import (
    SuiteFigures,
    TuningReport,
    compare_figures,
    format_paper_table,
    format_side_by_side,
    suite_figures,
    write_report,
)

# the paper's Tables 1 and 2 (paper-notes.md): step, pipeline x, vehicle x, drift, drift %
TABLE1 = (
    (1, 91.9, 75.7, -16.2, 202.5),
    (2, 80.8, 78.3, -2.5, 31.3),
    (3, 69.6, 73.3, 3.7, 46.3),
    (4, 58.5, 71.7, 13.2, 165.0),
    (5, 47.5, 69.5, 22.0, 275.0),
)
TABLE2 = (
    (1, 91.9, 85.9, -6.0, 75.0),
    (2, 80.8, 88.1, 7.3, 91.3),
    (3, 69.6, 68.5, -1.1, 13.8),
    (4, 58.5, 57.4, -1.1, 13.8),
    (5, 47.5, 55.2, 7.7, 96.3),
)


def _score(
    name: str,
    *,
    cost: float,
    steps: int,
    max_err: float,
    mean_drift: float,
    rms: float,
    outside: int,
    lost: int = 0,
    stop: str = "end_of_pipe",
    table: tuple[tuple[int, float, float, float, float], ...] = (),
) -> MissionScore:
    return MissionScore(
        name,
        cost,
        steps,
        max_err,
        max_err,
        mean_drift,
        rms,
        max_err,
        outside,
        outside == 0,
        lost,
        stop,
        table,
    )


def test_figures_by_hand() -> None:
    scores = [
        _score("a", cost=1.0, steps=10, max_err=4.0, mean_drift=2.0, rms=3.0, outside=0),
        _score(
            "b",
            cost=3.0,
            steps=30,
            max_err=12.0,
            mean_drift=6.0,
            rms=1.0,
            outside=3,
            lost=2,
            stop="left_envelope",
        ),
    ]
    fig = suite_figures(scores, suite="s", system="x", weights=[1.0, 3.0])
    assert fig.missions == 2
    assert fig.within_tolerance_pct == 50.0
    assert fig.steps_within_pct == pytest.approx(100 * 37 / 40)
    assert fig.mean_max_error_cm == pytest.approx(8.0)
    assert fig.p95_max_error_cm == pytest.approx(4.0 + 0.95 * 8.0)  # numpy's linear percentile
    assert fig.mean_abs_drift_cm == pytest.approx(4.0)
    assert fig.rms_cross_track_cm == pytest.approx(math.sqrt((10 * 9 + 30 * 1) / 40))
    assert (fig.lost_events, fig.left_envelope) == (2, 1)
    assert fig.cost == pytest.approx((1 * 1 + 3 * 3) / 4)


def test_verdicts_follow_each_figures_direction() -> None:
    base = dict(
        suite="s",
        system="x",
        missions=10,
        steps_within_pct=50.0,
        mean_max_error_cm=9.0,
        p95_max_error_cm=20.0,
        mean_abs_drift_cm=3.0,
        rms_cross_track_cm=4.0,
        lost_events=0,
        left_envelope=1,
        cost=2.0,
    )
    before = SuiteFigures(within_tolerance_pct=40.0, **base)
    after = SuiteFigures(within_tolerance_pct=90.0, **{**base, "cost": 1.0, "left_envelope": 3})
    verdicts = {c.key: c.verdict for c in compare_figures(before, after)}
    assert verdicts["within_tolerance_pct"] == "better"  # higher is better
    assert verdicts["cost"] == "better"  # lower is better
    assert verdicts["left_envelope"] == "worse"
    assert verdicts["lost_events"] == "equal"


def test_paper_table_format_lists_step_five_first() -> None:
    untuned = _score(
        "paper",
        cost=1.0,
        steps=5,
        max_err=22.0,
        mean_drift=11.5,
        rms=12.0,
        outside=3,
        table=TABLE1,
    )
    text = format_paper_table(untuned, title="Table 1")
    lines = [ln for ln in text.splitlines() if ln.startswith("| ")]
    assert lines[0].startswith("| AUV path | Actual location x-axis (cm) |")
    assert lines[1] == "| 5 | 47.5 | 69.5 | +22.0 | 275.0 |"  # the paper's first row
    assert lines[-1] == "| 1 | 91.9 | 75.7 | -16.2 | 202.5 |"
    tuned = _score(
        "paper", cost=0.5, steps=5, max_err=7.7, mean_drift=4.6, rms=5.0, outside=0, table=TABLE2
    )
    both = format_side_by_side(untuned, tuned).splitlines()
    assert both[2] == "| 5 | 47.5 | 69.5 | +22.0 | 275.0 | 55.2 | +7.7 | 96.3 |"


def test_report_json_and_markdown(tmp_path: Path) -> None:
    s1 = _score(
        "paper",
        cost=2.0,
        steps=5,
        max_err=22.0,
        mean_drift=11.5,
        rms=12.0,
        outside=3,
        table=TABLE1,
    )
    s2 = _score(
        "paper",
        cost=0.5,
        steps=5,
        max_err=float("nan"),
        mean_drift=4.6,
        rms=5.0,
        outside=0,
        table=TABLE2,
    )
    figs = {
        "validation": {
            "before": suite_figures([s1], suite="v", system="a"),
            "after": suite_figures([s2], suite="v", system="b"),
        }
    }
    history = (GenerationRecord(0, 2.0, 2.0, 2.0, 0.2, 1, 0.1, 0.1).to_dict(),)
    report = TuningReport(
        "pipetrack tune",
        {"seed": 1},
        {"generations": 0, "cost": 0.5, "initial_cost": 2.0, "elapsed_s": 1.0},
        history,
        figs,
        (s1, s2),
        {"x5.Left.sigma": 0.18},
    )
    paths = write_report(report, tmp_path)
    data = json.loads(paths["json"].read_text(encoding="utf-8"))  # strict JSON: no NaN
    assert data["paper"]["after"]["max_abs_drift_cm"] is None
    assert data["comparison"]["validation"][0]["key"] == "within_tolerance_pct"
    md = paths["markdown"].read_text(encoding="utf-8")
    assert "| 5 | 47.5 | 69.5 | +22.0 | 275.0 | 55.2 | +7.7 | 96.3 |" in md
    assert "Validation suite `v`" in md


def test_convergence_plot(tmp_path: Path) -> None:
    from pipetrack.plots.tuning import plot_convergence, save_convergence

    def history_of(scale: float) -> list[GenerationRecord]:
        return [
            GenerationRecord(
                g,
                scale / (g + 1) ** 2,
                1.2 * scale / (g + 1) ** 2,
                scale / (g + 1) ** 2,
                0.2,
                g * 6 + 1,
                float(g),
                1.0,
            )
            for g in range(6)
        ]

    history = history_of(100.0)  # costs from 100 down to 2.8: more than a factor 20
    fig = plot_convergence(history)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert list(ax.get_lines()[0].get_ydata()) == [r.best_so_far for r in history]
    short = [
        dataclasses.replace(r, best_cost=5.0, median_cost=6.0, best_so_far=5.0) for r in history
    ]
    assert plot_convergence(short).axes[0].get_yscale() == "linear"
    path = save_convergence([r.to_dict() for r in history], tmp_path / "c.png")
    assert path.stat().st_size > 1000


def test_a_tuning_result_plots_its_own_history() -> None:
    # the figure is the result's (TuningResult.plot, plots imported lazily), not the
    # session's: pipetrack tune writes it as convergence.png
    from pipetrack.steering import load_steering_fis
    from pipetrack.tuning.cmaes import TuningResult

    history = tuple(
        GenerationRecord(g, 10.0 - g, 11.0 - g, 10.0 - g, 0.2, 4 * g + 1, float(g), 1.0)
        for g in range(4)
    )
    result = TuningResult(
        system=load_steering_fis("paper"),
        z=(0.5,),
        cost=7.0,
        initial_cost=10.0,
        generations=3,
        evaluations=13,
        history=history,
        stop_reason="budget",
        settings={},
        elapsed_s=3.0,
        out_dir=None,
    )
    fig = result.plot(title="t")
    ax = fig.axes[0]
    assert ax.get_title() == "t"
    assert list(ax.get_lines()[0].get_ydata()) == [r.best_so_far for r in history]


def test_the_session_draws_nothing() -> None:
    # tuning/session.py writes files only: no import of pipetrack.plots or matplotlib,
    # at module level or inside a function (an AST walk sees both)
    import ast

    import pipetrack.tuning.session as session

    tree = ast.parse(Path(session.__file__).read_text(encoding="utf-8"))
    imported = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
    } | {node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert not {m for m in imported if m.startswith(("pipetrack.plots", "matplotlib"))}
    assert "plot" not in {f.name for f in dataclasses.fields(session.SessionOptions)}
