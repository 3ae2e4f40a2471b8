"""The fuzzy plots: each returns a figure and honours ``ax=``."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import load
from pipetrack.fuzzy.examples import paper_shaped, tipper
from pipetrack.plots.fuzzy import plot_memberships, plot_rules, plot_surface


def test_memberships_one_and_all() -> None:
    s = tipper()
    fig = plot_memberships(s)
    assert len([a for a in fig.axes if a.get_visible()]) == 3
    plt.close(fig)
    fig, ax = plt.subplots()
    assert plot_memberships(s, "food", ax=ax) is fig
    assert len(ax.get_lines()) == 2
    plt.close(fig)
    with pytest.raises(ConfigError):
        plot_memberships(s, ax=ax)


def test_rule_viewer_panels_and_explanation_plot() -> None:
    s = tipper()
    x = np.array([3.0, 8.0])
    fig = plot_rules(s, x)
    # 3 rule rows x (2 inputs + 1 output) + the last row (2 blank + 1 aggregate)
    assert len(fig.axes) == 4 * 3
    plt.close(fig)
    fig, ax = plt.subplots()
    assert s.explain(x).plot(ax=ax) is fig
    assert len(fig.axes) == 4 * 3
    plt.close(fig)
    big = paper_shaped()  # 13 rules
    fig = plot_rules(big, np.full(6, 0.5), points=21)
    assert len(fig.axes) == 14 * 7
    plt.close(fig)


def test_surface_3d_and_contour() -> None:
    s = tipper()
    fig = plot_surface(s, ("service", "food"), points=9)
    assert fig.axes[0].name == "3d"
    plt.close(fig)
    fig, ax = plt.subplots()
    plot_surface(s, ("food", "service"), ax=ax, points=9)
    assert len(fig.axes) == 2  # contour + colour bar
    plt.close(fig)
    with pytest.raises(ConfigError, match="not an input"):
        plot_surface(s, ("service", "tip"))


def test_sugeno_viewer_and_output_terms() -> None:
    s = load(Path(__file__).parent / "data" / "sugeno_example.fis")
    fig = plot_rules(s, [0.2, 1.0], points=21)
    assert len(fig.axes) == 4 * 3
    plt.close(fig)
    fig = plot_memberships(s, "u")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[0] == "k = 1.25"
    plt.close(fig)
