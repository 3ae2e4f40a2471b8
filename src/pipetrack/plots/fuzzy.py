"""Plots of fuzzy systems: membership functions, a rule viewer, control surfaces.

matplotlib is imported inside each function (with the ``Agg`` backend), so
importing this module is cheap. Every function takes ``ax=None`` and returns
the figure.

* :func:`plot_memberships` -- the terms of one variable (or all of them);
* :func:`plot_rules` -- MATLAB's rule viewer (``ruleview``; the paper's
  Fig. 8): one row per rule with each input term shaded up to its
  membership and the rule's implied output set, and a last row with the
  aggregated output set and the crisp output;
* :func:`plot_surface` -- an output over two inputs with the others fixed
  (MATLAB's ``gensurf``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from pipetrack.fuzzy import FuzzySystem, Variable

__all__ = ["plot_memberships", "plot_rules", "plot_surface"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _term_curves(var: Variable, points: int) -> tuple[np.ndarray, list[tuple[str, np.ndarray]]]:
    lo, hi = var.range
    x = np.linspace(lo, hi, points)
    curves = []
    for t in var.terms:
        if t.mf in ("constant", "linear") or (t.mf == "function" and t.expression.names - {"x"}):
            continue  # Takagi-Sugeno values, not memberships
        curves.append((t.name, t.evaluate(x)))
    return x, curves


def plot_memberships(
    system: FuzzySystem,
    variable: str | None = None,
    *,
    ax: Axes | None = None,
    points: int = 501,
) -> Figure:
    """Plot the terms of one variable, or of every variable.

    Parameters
    ----------
    system
        The system.
    variable
        An input or output name; ``None`` draws every variable in a grid of
        panels (then ``ax`` must be ``None``).
    ax
        Axes to draw on (one variable only).
    points
        Samples across the range.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    plt = _pyplot()
    from pipetrack.errors import ConfigError

    if variable is None:
        if ax is not None:
            raise ConfigError("plot_memberships: ax= needs one variable; got variable=None")
        names = system.input_names + system.output_names
        cols = min(3, len(names))
        rows = (len(names) + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.6 * rows), squeeze=False)
        for a, name in zip(axes.ravel(), names, strict=False):
            plot_memberships(system, name, ax=a, points=points)
        for a in axes.ravel()[len(names) :]:
            a.set_visible(False)
        fig.suptitle(f"{system.name}: membership functions")
        fig.tight_layout()
        return fig  # type: ignore[no-any-return]
    var = system.variable(variable)
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 3.0))
    else:
        fig = ax.figure
    role = "input" if variable in system.input_names else "output"
    o = system.output_names.index(variable) if role == "output" else -1
    if role == "output" and system.output_kinds[o] == "sugeno" and not system.is_tsukamoto(o):
        for t in var.terms:
            if t.mf == "constant":
                ax.axvline(t.params[0], label=f"{t.name} = {t.params[0]:g}")
            elif t.mf == "function":
                ax.plot([], [], " ", label=f"{t.name}: {t.formula}")
            else:
                ax.plot([], [], " ", label=f"{t.name}: linear {list(t.params)}")
        ax.set_xlim(*var.range)
    else:
        x, curves = _term_curves(var, points)
        for name, y in curves:
            ax.plot(x, y, label=name)
        ax.set_xlim(*var.range)
    ax.set_ylim(-0.03, 1.05)
    ax.set_title(f"{role} {var.name}")
    ax.set_ylabel("membership")
    ax.legend(fontsize="small", loc="best")
    return fig  # type: ignore[no-any-return]


def plot_rules(  # over 80 lines: a plotting routine, one grid of rule panels
    system: FuzzySystem,
    x: Sequence[float] | np.ndarray,
    *,
    ax: Axes | None = None,
    points: int = 201,
) -> Figure:
    """MATLAB-style rule viewer for one sample.

    Parameters
    ----------
    system
        The system.
    x
        One sample, shape (n_inputs,).
    ax
        An axes whose area is split into the viewer's grid of panels
        (``None``: a new figure).
    points
        Samples across each input range.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    plt = _pyplot()
    ex = system.explain(np.asarray(x, dtype=np.float64))
    n_in, n_out, R = len(system.inputs), len(system.outputs), len(system.rules)
    rows, cols = R + 1, n_in + n_out
    if ax is None:
        fig = plt.figure(figsize=(1.6 * cols + 1.0, 0.42 * rows + 1.2))
        gs = fig.add_gridspec(rows, cols, hspace=0.08, wspace=0.08)
    else:
        fig = ax.figure
        spec = ax.get_subplotspec()
        if spec is None:
            from pipetrack.errors import ConfigError

            raise ConfigError("plot_rules: ax= must be a grid subplot (it is split into panels)")
        gs = spec.subgridspec(rows, cols, hspace=0.08, wspace=0.08)
        ax.remove()
    curves = [_term_curves(v, points) for v in system.inputs]
    for r, rule in enumerate(system.rules):
        for i, var in enumerate(system.inputs):
            a = fig.add_subplot(gs[r, i])
            a.set_xticks([])
            a.set_yticks([])
            a.set_ylim(0, 1.05)
            a.set_xlim(*var.range)
            idx = rule.antecedent[i]
            if idx:
                xs, cs = curves[i]
                y = cs[abs(idx) - 1][1]
                y = 1.0 - y if idx < 0 else y
                mu = ex.memberships[i][abs(idx) - 1]
                level = 1.0 - mu if idx < 0 else mu
                a.plot(xs, y, color="0.3", lw=0.8)
                a.fill_between(xs, np.minimum(y, level), color="#e8b800", alpha=0.8)
            a.axvline(ex.used_inputs[i], color="red", lw=0.8)
            if r == 0:
                a.set_title(f"{var.name} = {ex.used_inputs[i]:.3g}", fontsize="small")
            if i == 0:
                a.set_ylabel(str(r + 1), rotation=0, fontsize="small", labelpad=8)
        for o, var in enumerate(system.outputs):
            a = fig.add_subplot(gs[r, n_in + o])
            a.set_xticks([])
            a.set_yticks([])
            a.set_xlim(*var.range)
            a.set_ylim(0, 1.05)
            if rule.consequent[o]:
                if system.output_kinds[o] == "mamdani":
                    a.fill_between(ex.grids[o], ex.rule_sets[o][r], color="#3a6fc4", alpha=0.8)
                else:
                    z = ex.rule_values[r, o]
                    if np.isfinite(z):
                        a.vlines(z, 0, ex.firing[r], color="#3a6fc4", lw=2)
            if r == 0:
                a.set_title(var.name, fontsize="small")
    for o, var in enumerate(system.outputs):
        a = fig.add_subplot(gs[R, n_in + o])
        a.set_yticks([])
        a.set_xlim(*var.range)
        if system.output_kinds[o] == "mamdani":
            a.fill_between(ex.grids[o], ex.aggregated[o], color="#3a6fc4", alpha=0.8)
            a.set_ylim(0, 1.05)
        else:
            a.vlines(ex.grids[o], 0, ex.aggregated[o], color="#3a6fc4", lw=2)
        a.axvline(ex.outputs[o], color="red", lw=1.2)
        flag = "" if ex.fired[o] else " (no rule fired)"
        a.set_xlabel(f"{var.name} = {ex.outputs[o]:.4g}{flag}", fontsize="small")
        a.tick_params(labelsize="x-small")
    for i in range(n_in):
        a = fig.add_subplot(gs[R, i])
        a.axis("off")
    fig.suptitle(f"{system.name}: rule viewer", fontsize="medium")
    return fig  # type: ignore[no-any-return]


def plot_surface(
    system: FuzzySystem,
    inputs: tuple[str, str],
    *,
    at: Mapping[str, float] | None = None,
    output: str | None = None,
    ax: Axes | None = None,
    points: int = 41,
) -> Figure:
    """An output as a function of two inputs, the others held fixed.

    Parameters
    ----------
    system
        The system.
    inputs
        The two input names on the horizontal axes.
    at
        Values of the other inputs (missing ones: their range midpoints).
    output
        Output name (default: the first).
    ax
        Axes: a 3-D axes gets a surface, a 2-D one a filled contour plot;
        ``None`` makes a 3-D plot.
    points
        Grid points per input.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    from pipetrack.errors import ConfigError

    plt = _pyplot()
    names = system.input_names
    a_name, b_name = inputs
    for n in inputs:
        if n not in names:
            raise ConfigError(f"plot_surface: {n!r} is not an input; expected one of {names}")
    if a_name == b_name:
        raise ConfigError(f"plot_surface: the two inputs are both {a_name!r}; expected two")
    out_name = output or system.output_names[0]
    if out_name not in system.output_names:
        raise ConfigError(
            f"plot_surface: {out_name!r} is not an output; expected one of {system.output_names}"
        )
    o = system.output_names.index(out_name)
    base = np.array([0.5 * (v.range[0] + v.range[1]) for v in system.inputs])
    for k, v in (at or {}).items():
        if k not in names:
            raise ConfigError(f"plot_surface: at= names {k!r}, not an input")
        base[names.index(k)] = float(v)
    ia, ib = names.index(a_name), names.index(b_name)
    ga = np.linspace(*system.inputs[ia].range, points)
    gb = np.linspace(*system.inputs[ib].range, points)
    A, B = np.meshgrid(ga, gb)
    X = np.tile(base, (A.size, 1))
    X[:, ia] = A.ravel()
    X[:, ib] = B.ravel()
    Z = system.evaluate(X)[:, o].reshape(A.shape)
    if ax is None:
        fig = plt.figure(figsize=(6.0, 4.6))
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.figure
    if hasattr(ax, "plot_surface"):
        ax3: Any = ax
        ax3.plot_surface(A, B, Z, cmap="viridis", linewidth=0, antialiased=True)
        ax3.set_zlabel(out_name)
    else:
        cs = ax.contourf(A, B, Z, levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=out_name)
    ax.set_xlabel(a_name)
    ax.set_ylabel(b_name)
    others = ", ".join(f"{n}={base[k]:.3g}" for k, n in enumerate(names) if k not in (ia, ib))
    ax.set_title(
        f"{system.name}: {out_name}({a_name}, {b_name})" + (f"\n{others}" if others else "")
    )
    return fig  # type: ignore[no-any-return]
