"""Main-effects and interaction plots of a design of experiments (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from invrecon.uncertainty.doe import Design, ResponseAnalysis


def plot_effects(
    design: Design,
    trials: Mapping[str, np.ndarray],
    analyses: Mapping[str, ResponseAnalysis],
    path: str | Path,
    gradient_effects: Mapping[str, Mapping[str, float]] | None = None,
) -> Path:
    """Write the main-effects plot and the largest interaction of each response to ``path``.

    Left, each factor's mean response at its low and high level (a solid segment, red where p < 0.05),
    with the gradient sensitivity drawn as a dashed segment of the same slope through the grand mean;
    right, the interaction plot of the response's largest two-factor interaction chain (the mean at
    the four level pairs of its first member's factors).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(trials)
    k = len(design.factors)
    figure, axes = plt.subplots(
        len(names), 2, figsize=(13, 3.4 * len(names)), gridspec_kw={"width_ratios": [3.2, 1]}, squeeze=False
    )
    for row, name in enumerate(names):
        y = np.asarray(trials[name])
        analysis = analyses[name]
        ax = axes[row, 0]
        for i, factor in enumerate(design.factors):
            column = design.matrix[:, i]
            low, high = y[column < 0].mean(), y[column > 0].mean()
            colour = "tab:red" if factor in analysis.significant else "tab:blue"
            ax.plot([i - 0.3, i + 0.3], [low, high], "o-", color=colour)
            if gradient_effects:
                half = gradient_effects[name][factor] / 2.0
                ax.plot([i - 0.3, i + 0.3], [analysis.mean - half, analysis.mean + half], "--", color="0.4")
        ax.axhline(analysis.mean, color="0.7", lw=0.8)
        ax.set_xticks(range(k), design.factors, rotation=30, ha="right")
        ax.set_ylabel(name)
        ax.set_title(f"{name}: main effects (low, high; red p < 0.05; dashed: gradient)", fontsize=10)
        ax = axes[row, 1]
        if analysis.interactions:
            chain = max(analysis.interactions, key=lambda c: abs(analysis.interactions[c]))
            first, second = (design.factors.index(f) for f in chain.split(":"))
            for level, style in ((-1.0, "o-"), (1.0, "s--")):
                means = [
                    y[(design.matrix[:, first] == a) & (design.matrix[:, second] == level)].mean()
                    for a in (-1.0, 1.0)
                ]
                ax.plot([-1, 1], means, style, label=f"{design.factors[second]} = {level:+.0f}")
            ax.set_xticks([-1, 1])
            ax.set_xlabel(design.factors[first])
            ax.set_title(f"interaction {chain} (with its aliases)", fontsize=10)
            ax.legend(fontsize=8)
        else:
            ax.set_axis_off()
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_sweep(outputs: Mapping[str, np.ndarray], path: str | Path, bins: int = 40) -> Path:
    """Write the histogram of each output of a Monte Carlo sweep, with its 95 % range, and the
    scatter of the rest positions (``rest_x_m``, ``rest_y_m``, SAE axes: x up the page, y to the right)
    to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(outputs)
    figure, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 3.8))
    for ax, name in zip(axes, names, strict=False):
        values = np.asarray(outputs[name])
        ax.hist(values, bins=bins, color="tab:blue", alpha=0.8)
        for q in np.quantile(values, [0.025, 0.975]):
            ax.axvline(q, color="tab:red", ls="--", lw=1)
        ax.set_xlabel(name)
        ax.set_title(f"{name}: mean {values.mean():.3g}, sd {values.std(ddof=1):.3g}", fontsize=9)
    ax = axes[-1]
    if "rest_x_m" in outputs and "rest_y_m" in outputs:
        ax.scatter(outputs["rest_y_m"], outputs["rest_x_m"], s=2, alpha=0.3)
        ax.set_xlabel("rest y [m] (right)")
        ax.set_ylabel("rest x [m] (forward)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("rest positions of the CG", fontsize=9)
    else:
        ax.set_axis_off()
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
