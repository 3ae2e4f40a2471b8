"""Tuning reports: before/after figures, the paper's tables, JSON and Markdown.

Summary figures of a system on a suite (:class:`SuiteFigures`), each with the
direction that is better:

=========================  ======  ==============================================
figure                     better  meaning
=========================  ======  ==============================================
``within_tolerance_pct``   higher  missions whose every step is within tolerance
``steps_within_pct``       higher  steps within tolerance, over all missions
``mean_max_error_cm``      lower   mean over missions of the worst step's error
``p95_max_error_cm``       lower   95th percentile of the worst step's error
``mean_abs_drift_cm``      lower   mean over missions of the mean ``|drift|``
``rms_cross_track_cm``     lower   RMS cross-track error over all steps
``lost_events``            lower   times the pipeline went out of view
``left_envelope``          lower   missions that drifted out of the envelope
``cost``                   lower   the closed-loop cost (:mod:`~pipetrack.tuning.cost`)
=========================  ======  ==============================================

The error of a step is ``max(|drift|, |cross-track|)``, the quantity the
simulator compares with the tolerance.

The paper's Tables 1-2 list, per step of the one-image experiment, the
actual (pipeline) x, the simulated (vehicle) x, the drift and the drift as a
percentage of the 8 cm tolerance, step 5 first; :func:`format_paper_table`
prints that format and :func:`format_side_by_side` puts the untuned and the
tuned system next to each other.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipetrack.tuning.checkpoint import atomic_write_text
from pipetrack.tuning.cost import MissionScore

__all__ = [
    "FIGURES",
    "Comparison",
    "SuiteFigures",
    "TuningReport",
    "compare_figures",
    "format_comparison",
    "format_paper_table",
    "format_side_by_side",
    "suite_figures",
    "write_report",
]

#: (key, label, better) of every summary figure.
FIGURES: tuple[tuple[str, str, str], ...] = (
    ("within_tolerance_pct", "missions within tolerance (%)", "higher"),
    ("steps_within_pct", "steps within tolerance (%)", "higher"),
    ("mean_max_error_cm", "mean worst-step error (cm)", "lower"),
    ("p95_max_error_cm", "95th pct worst-step error (cm)", "lower"),
    ("mean_abs_drift_cm", "mean |drift| (cm)", "lower"),
    ("rms_cross_track_cm", "RMS cross-track (cm)", "lower"),
    ("lost_events", "lost events", "lower"),
    ("left_envelope", "missions off the envelope", "lower"),
    ("cost", "cost", "lower"),
)


@dataclass(frozen=True, slots=True)
class SuiteFigures:
    """Summary figures of one system on one suite.

    Attributes
    ----------
    suite, system, missions
        The suite's and the system's names, and the missions flown.
    within_tolerance_pct, steps_within_pct, mean_max_error_cm, p95_max_error_cm
        See the table in the module docstring.
    mean_abs_drift_cm, rms_cross_track_cm, lost_events, left_envelope, cost
        See the table in the module docstring.
    """

    suite: str
    system: str
    missions: int
    within_tolerance_pct: float
    steps_within_pct: float
    mean_max_error_cm: float
    p95_max_error_cm: float
    mean_abs_drift_cm: float
    rms_cross_track_cm: float
    lost_events: int
    left_envelope: int
    cost: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (NaN -> None)."""
        return {k: _clean(v) for k, v in asdict(self).items()}


def _clean(v: Any) -> Any:
    if isinstance(v, float):
        return None if not math.isfinite(v) else round(v, 6)
    return v


def _nanmean(values: Sequence[float]) -> float:
    a = np.asarray(values, dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(np.mean(a)) if a.size else float("nan")


def suite_figures(
    scores: Sequence[MissionScore],
    *,
    suite: str,
    system: str,
    weights: Sequence[float] | None = None,
) -> SuiteFigures:
    """Summary figures from per-mission scores.

    Parameters
    ----------
    scores
        One :class:`~pipetrack.tuning.cost.MissionScore` per scenario.
    suite, system
        Names for the table.
    weights
        Scenario weights for the cost (default: equal).

    Returns
    -------
    SuiteFigures
    """
    n = len(scores)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
    steps = sum(s.n_steps for s in scores)
    outside = sum(s.steps_outside for s in scores)
    max_err = np.array([s.max_error_cm for s in scores], dtype=np.float64)
    finite = max_err[np.isfinite(max_err)]
    sq = sum(s.n_steps * s.rms_cross_track_cm**2 for s in scores if s.n_steps)
    return SuiteFigures(
        suite=suite,
        system=system,
        missions=n,
        within_tolerance_pct=100.0 * sum(s.within_tolerance for s in scores) / max(n, 1),
        steps_within_pct=100.0 * (steps - outside) / steps if steps else float("nan"),
        mean_max_error_cm=float(np.mean(finite)) if finite.size else float("nan"),
        p95_max_error_cm=float(np.percentile(finite, 95)) if finite.size else float("nan"),
        mean_abs_drift_cm=_nanmean([s.mean_abs_drift_cm for s in scores]),
        rms_cross_track_cm=math.sqrt(sq / steps) if steps else float("nan"),
        lost_events=sum(s.lost_events for s in scores),
        left_envelope=sum(s.stop_reason == "left_envelope" for s in scores),
        cost=float(np.dot(w, [s.cost for s in scores]) / np.sum(w)),
    )


@dataclass(frozen=True, slots=True)
class Comparison:
    """One figure before and after tuning.

    Attributes
    ----------
    key, label
        The figure.
    before, after
        Its values.
    verdict
        ``"better"``, ``"equal"`` or ``"worse"`` for the tuned system.
    """

    key: str
    label: str
    before: float
    after: float
    verdict: str


def compare_figures(before: SuiteFigures, after: SuiteFigures) -> list[Comparison]:
    """Every figure of :data:`FIGURES`, before vs after, with a verdict.

    Parameters
    ----------
    before, after
        Figures of the untuned and the tuned system on the same suite.

    Returns
    -------
    list of Comparison
    """
    out = []
    for key, label, better in FIGURES:
        b = float(getattr(before, key))
        a = float(getattr(after, key))
        if not (math.isfinite(a) and math.isfinite(b)) or math.isclose(a, b, abs_tol=1e-9):
            verdict = "equal"
        elif (a < b) == (better == "lower"):
            verdict = "better"
        else:
            verdict = "worse"
        out.append(Comparison(key, label, b, a, verdict))
    return out


def _fmt(v: float, nd: int = 1) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.{nd}f}"


def _signed(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:+.1f}"


def format_paper_table(score: MissionScore, *, title: str = "") -> str:
    """A Markdown table in the format of the paper's Tables 1-2 (step 5 first).

    Parameters
    ----------
    score
        The mission (usually the ``paper`` scenario).
    title
        A caption line above the table.

    Returns
    -------
    str
    """
    lines = [f"**{title}**", ""] if title else []
    lines += [
        "| AUV path | Actual location x-axis (cm) | Simulated result x-axis (cm) "
        "| Drift (cm) | Percentage of Drift (%) |",
        "|---|---|---|---|---|",
    ]
    for step, px, vx, drift, pct in sorted(score.table, key=lambda r: -r[0]):
        lines.append(f"| {step} | {_fmt(px)} | {_fmt(vx)} | {_signed(drift)} | {_fmt(pct)} |")
    return "\n".join(lines)


def format_side_by_side(before: MissionScore, after: MissionScore) -> str:
    """The paper's Tables 1 and 2 side by side: untuned and tuned, step 5 first.

    Parameters
    ----------
    before, after
        The same scenario flown by the untuned and the tuned system.

    Returns
    -------
    str
        Markdown.
    """
    lines = [
        "| AUV path | Actual x (cm) | untuned x (cm) | drift (cm) | drift (%) "
        "| tuned x (cm) | drift (cm) | drift (%) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows_b = {r[0]: r for r in before.table}
    rows_a = {r[0]: r for r in after.table}
    for step in sorted(set(rows_b) | set(rows_a), reverse=True):
        b = rows_b.get(step, (step, math.nan, math.nan, math.nan, math.nan))
        a = rows_a.get(step, (step, math.nan, math.nan, math.nan, math.nan))
        px = b[1] if math.isfinite(b[1]) else a[1]
        lines.append(
            f"| {step} | {_fmt(px)} | {_fmt(b[2])} | {_signed(b[3])} | {_fmt(b[4])} "
            f"| {_fmt(a[2])} | {_signed(a[3])} | {_fmt(a[4])} |"
        )
    return "\n".join(lines)


def format_comparison(rows: Sequence[Comparison], *, title: str = "") -> str:
    """Before/after figures as a Markdown table."""
    lines = [f"**{title}**", ""] if title else []
    lines += ["| figure | untuned | tuned | |", "|---|---|---|---|"]
    for c in rows:
        nd = 0 if c.key in ("lost_events", "left_envelope") else (3 if c.key == "cost" else 1)
        lines.append(f"| {c.label} | {_fmt(c.before, nd)} | {_fmt(c.after, nd)} | {c.verdict} |")
    return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class TuningReport:
    """Everything a tuning run reports (written as ``report.json`` and ``report.md``).

    Attributes
    ----------
    command
        The command line that made the run (or a description).
    settings
        The run's settings (seed, population, space, objective).
    result
        Generations, evaluations, costs, stop reason, elapsed time.
    history
        One record per generation (``GenerationRecord.to_dict()``).
    figures
        ``{"training": {...}, "validation": {...}}``, each
        ``{"before": SuiteFigures, "after": SuiteFigures}``.
    paper
        ``(before, after)`` scores of the ``paper`` scenario, or None.
    parameters
        Slot name -> tuned value.
    """

    command: str
    settings: dict[str, Any]
    result: dict[str, Any]
    history: tuple[dict[str, Any], ...]
    figures: dict[str, dict[str, SuiteFigures]]
    paper: tuple[MissionScore, MissionScore] | None
    parameters: dict[str, float]

    def comparisons(self) -> dict[str, list[Comparison]]:
        """Before/after comparison per suite role."""
        return {
            role: compare_figures(pair["before"], pair["after"])
            for role, pair in self.figures.items()
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready report."""
        out: dict[str, Any] = {
            "command": self.command,
            "settings": self.settings,
            "result": self.result,
            "figures": {
                role: {k: v.to_dict() for k, v in pair.items()}
                for role, pair in self.figures.items()
            },
            "comparison": {
                role: [
                    {**asdict(c), "before": _clean(c.before), "after": _clean(c.after)}
                    for c in rows
                ]
                for role, rows in self.comparisons().items()
            },
            "parameters": {k: _clean(v) for k, v in self.parameters.items()},
            "history": list(self.history),
        }
        if self.paper is not None:
            b, a = self.paper
            out["paper"] = {
                "before": {
                    "table": [list(r) for r in b.table],
                    "max_abs_drift_cm": _clean(b.max_abs_drift_cm),
                },
                "after": {
                    "table": [list(r) for r in a.table],
                    "max_abs_drift_cm": _clean(a.max_abs_drift_cm),
                },
            }
        return out

    def to_json(self) -> str:
        """The report as JSON text (no NaN)."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def to_markdown(self) -> str:
        """The report as Markdown: the tables a reader wants."""
        r = self.result
        lines = [
            "# Tuning report",
            "",
            f"Command: `{self.command}`",
            "",
            f"- generations: {r.get('generations')}, evaluations: {r.get('evaluations')}, "
            f"stopped: {r.get('stop_reason')}, elapsed: {r.get('elapsed_s', 0.0):.0f} s",
            f"- training cost: {r.get('initial_cost', math.nan):.4g} -> "
            f"{r.get('cost', math.nan):.4g}",
        ]
        if r.get("selection_cost") is not None:
            lines.append(
                f"- selected on suite `{r.get('selection_suite')}`: generation "
                f"{r.get('selected_generation')}'s best, selection cost "
                f"{r['selection_cost']:.4g} (lowest training cost seen: "
                f"{r.get('best_training_cost', math.nan):.4g})"
            )
        lines.append("")
        if self.paper is not None:
            b, a = self.paper
            lines += [
                "## The paper's experiment (Tables 1 and 2 side by side)",
                "",
                format_side_by_side(b, a),
                "",
                f"Worst drift: {_fmt(b.max_abs_drift_cm)} cm untuned, "
                f"{_fmt(a.max_abs_drift_cm)} cm tuned (paper: 22.0 and 7.7 cm).",
                "",
                format_paper_table(b, title="Before tuning (the paper's Table 1 format)"),
                "",
                format_paper_table(a, title="After tuning (the paper's Table 2 format)"),
                "",
            ]
        for role, rows in self.comparisons().items():
            fig = self.figures[role]["after"]
            lines += [
                f"## {role.capitalize()} suite `{fig.suite}` ({fig.missions} missions)",
                "",
                format_comparison(rows),
                "",
            ]
        return "\n".join(lines)


def write_report(report: TuningReport, out_dir: str | Path) -> dict[str, Path]:
    """Write ``report.json`` and ``report.md`` into ``out_dir``.

    Parameters
    ----------
    report
        The report.
    out_dir
        Folder (created).

    Returns
    -------
    dict
        ``{"json": path, "markdown": path}``.
    """
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {"json": folder / "report.json", "markdown": folder / "report.md"}
    atomic_write_text(paths["json"], report.to_json() + "\n")
    atomic_write_text(paths["markdown"], report.to_markdown() + "\n")
    return paths
