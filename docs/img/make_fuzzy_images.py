"""Make the pictures of docs/fuzzy.md (run: .venv/bin/python docs/img/make_fuzzy_images.py).

Writes into docs/img/, from the shipped ``src/pipetrack/data/paper.fis``:

* fuzzy_memberships.png: the terms of every variable;
* fuzzy_rules.png: the rule viewer (the paper's Fig. 8) at one sample;
* fuzzy_surface.png: the set point over the two position inputs x5, x6.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

from pipetrack.fuzzy import load
from pipetrack.plots.fuzzy import plot_memberships, plot_rules, plot_surface

HERE = Path(__file__).resolve().parent
PAPER = HERE.parents[1] / "src" / "pipetrack" / "data" / "paper.fis"


def main() -> None:
    s = load(PAPER)
    at = {"x1": 0.3, "x2": 0.5, "x3": 0.4, "x4": 0.6, "x5": 0.35, "x6": 0.55}
    figures = {
        "fuzzy_memberships.png": plot_memberships(s),
        "fuzzy_rules.png": plot_rules(s, [at[n] for n in s.input_names]),
        "fuzzy_surface.png": plot_surface(s, ("x5", "x6"), at=at),
    }
    for name, fig in figures.items():
        fig.savefig(HERE / name, dpi=90, bbox_inches="tight")
        plt.close(fig)
        print(HERE / name)


if __name__ == "__main__":
    main()
