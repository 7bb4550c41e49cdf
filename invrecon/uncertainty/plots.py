"""Main-effects and interaction plots of a design of experiments, the histograms of a Monte Carlo
sweep and of a posterior (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from invrecon.uncertainty.doe import Design, ResponseAnalysis

if TYPE_CHECKING:
    from invrecon.inverse.result import Estimate


def plot_effects(
    design: Design,
    trials: Mapping[str, np.ndarray],
    analyses: Mapping[str, ResponseAnalysis],
    path: str | Path,
    gradient_effects: Mapping[str, Mapping[str, float]] | None = None,
    display: Mapping[str, tuple[str, float]] | None = None,
) -> Path:
    """Write the main-effects plot and the largest interaction of each response to ``path``.

    Left, each factor's mean response at its low and high level (a solid segment, red where p < 0.05),
    with the gradient sensitivity drawn as a dashed segment of the same slope through the grand mean;
    right, the interaction plot of the response's largest two-factor interaction chain (the mean at
    the four level pairs of its first member's factors). ``display`` gives a response's axis label and
    the size of its display unit in the response's own unit (``{"rest_x_m": ("rest x [ft]", 0.3048)}``);
    without it a response is drawn in its own unit under its name.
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
        label, size = (display or {}).get(name, (name, 1.0))
        y = np.asarray(trials[name]) / size
        analysis = analyses[name]
        mean = analysis.mean / size
        ax = axes[row, 0]
        for i, factor in enumerate(design.factors):
            column = design.matrix[:, i]
            low, high = y[column < 0].mean(), y[column > 0].mean()
            colour = "tab:red" if factor in analysis.significant else "tab:blue"
            ax.plot([i - 0.3, i + 0.3], [low, high], "o-", color=colour)
            if gradient_effects:
                half = gradient_effects[name][factor] / size / 2.0
                ax.plot([i - 0.3, i + 0.3], [mean - half, mean + half], "--", color="0.4")
        ax.axhline(mean, color="0.7", lw=0.8)
        ax.set_xticks(range(k), design.factors, rotation=30, ha="right")
        ax.set_ylabel(label)
        ax.set_title(f"{label}: main effects (low, high; red p < 0.05; dashed: gradient)", fontsize=10)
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
    return _save(figure, path)


def plot_sweep(
    outputs: Mapping[str, np.ndarray],
    path: str | Path,
    bins: int = 40,
    display: Mapping[str, tuple[str, float]] | None = None,
) -> Path:
    """Write the histogram of each output of a Monte Carlo sweep, with its 95 % range, and the
    scatter of the rest positions (``rest_x_m``, ``rest_y_m``, SAE axes: x up the page, y to the right)
    to ``path``. ``display`` gives an output's axis label and display unit, as for
    :func:`plot_effects`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(outputs)
    shown = {name: (display or {}).get(name, (name, 1.0)) for name in names}
    values_of = {name: np.asarray(outputs[name]) / shown[name][1] for name in names}
    figure, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 3.8))
    for ax, name in zip(axes, names, strict=False):
        values = values_of[name]
        ax.hist(values, bins=bins, color="tab:blue", alpha=0.8)
        for q in np.quantile(values, [0.025, 0.975]):
            ax.axvline(q, color="tab:red", ls="--", lw=1)
        ax.set_xlabel(shown[name][0])
        ax.set_title(f"{shown[name][0]}: mean {values.mean():.3g}, sd {values.std(ddof=1):.3g}", fontsize=9)
    ax = axes[-1]
    if "rest_x_m" in outputs and "rest_y_m" in outputs:
        ax.scatter(values_of["rest_y_m"], values_of["rest_x_m"], s=2, alpha=0.3)
        ax.set_xlabel(f"{shown['rest_y_m'][0]} (right)")
        ax.set_ylabel(f"{shown['rest_x_m'][0]} (forward)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("rest positions of the CG", fontsize=9)
    else:
        ax.set_axis_off()
    return _save(figure, path)


def plot_posterior(
    values: Mapping[str, np.ndarray],
    weights: np.ndarray,
    laplace: Mapping[str, Estimate],
    path: str | Path,
    display: Mapping[str, tuple[str, float]] | None = None,
    pair: tuple[str, str] | None = None,
    bins: int = 40,
    label: str = "posterior",
) -> Path:
    """Write the weighted histogram of each posterior quantity, with its 95 % interval (red, dashed) and
    the Laplace approximation's normal and interval (black) beside it, and the scatter of a ``pair`` of
    them, to ``path``; ``label`` names the draws (``re-solved`` for the sampling distribution of
    :mod:`invrecon.uncertainty.sampling`, whose weights are equal).

    ``values`` are the quantities at each draw, ``weights`` the draws' normalised weights (equal for
    NUTS), ``laplace`` each quantity's :class:`~invrecon.inverse.result.Estimate` of the solve (its
    normal drawn from ``value`` and ``sd``, its interval at ``lo``, ``hi``; none where it has no
    ``sd``). ``display`` gives a quantity's axis label and the size of its display unit in its own
    unit, as for :func:`plot_effects`. The scatter shows 1,000 draws resampled by weight.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from invrecon.uncertainty.posterior import weighted_quantiles

    names = list(values)
    shown = {name: (display or {}).get(name, (name, 1.0)) for name in names}
    scaled = {name: np.asarray(values[name], float) / shown[name][1] for name in names}
    weights = np.asarray(weights, float)
    panels = len(names) + (pair is not None)
    columns = min(panels, 3)
    rows = -(-panels // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4.4 * columns, 3.6 * rows), squeeze=False)
    flat = axes.ravel()
    for ax, name in zip(flat, names, strict=False):
        v, size = scaled[name], shown[name][1]
        ax.hist(v, bins=bins, weights=weights, density=True, color="tab:blue", alpha=0.7, label=label)
        for q in weighted_quantiles(v, weights, (0.025, 0.975)):
            ax.axvline(q, color="tab:red", ls="--", lw=1)
        e = laplace[name]
        if e.sd:
            centre, sd = e.value / size, e.sd / size
            grid = np.linspace(min(v.min(), e.lo / size), max(v.max(), e.hi / size), 200)
            density = np.exp(-0.5 * ((grid - centre) / sd) ** 2) / (sd * np.sqrt(2.0 * np.pi))
            ax.plot(grid, density, color="black", lw=1, label="Laplace")
            for q in (e.lo / size, e.hi / size):
                ax.axvline(q, color="black", ls=":", lw=1)
        ax.set_xlabel(shown[name][0])
        ax.set_title(shown[name][0], fontsize=9)
        ax.legend(fontsize=7)
    if pair is not None:
        ax = flat[len(names)]
        chosen = np.random.default_rng(0).choice(len(weights), size=min(1000, len(weights)), p=weights)
        ax.scatter(scaled[pair[0]][chosen], scaled[pair[1]][chosen], s=3, alpha=0.4)
        ax.set_xlabel(shown[pair[0]][0])
        ax.set_ylabel(shown[pair[1]][0])
        ax.set_title(f"{label} draws", fontsize=9)
    for ax in flat[panels:]:
        ax.set_axis_off()
    return _save(figure, path)


def plot_impact_quantities(
    values_of: Mapping[str, Mapping[str, np.ndarray]],
    laplace_of: Mapping[str, Mapping],
    weights: np.ndarray,
    path: str | Path,
    units,
    label: str = "posterior",
) -> Path:
    """:func:`plot_posterior` of each vehicle's impact speed and delta-V, with the scatter of the two
    impact speeds: ``values_of`` and ``laplace_of`` (the solve's
    :class:`~invrecon.inverse.result.Estimate` s) keyed by vehicle id, then by quantity, as
    :func:`invrecon.uncertainty.posterior.impact_values` gives them; speeds shown in ``units``
    (:mod:`invrecon.report.units`)."""
    values, laplace, display = {}, {}, {}
    for vid, quantities in values_of.items():
        for key in ("impact_speed", "delta_v"):
            name = f"{vid}.{key}"
            values[name] = quantities[key]
            laplace[name] = laplace_of[vid][key]
            title = "impact speed" if key == "impact_speed" else "delta-V"
            display[name] = (f"{vid} {title} [{units.label('speed')}]", units.unit("speed").size)
    vehicles = list(values_of)
    pair = (f"{vehicles[0]}.impact_speed", f"{vehicles[1]}.impact_speed") if len(vehicles) == 2 else None
    return plot_posterior(values, weights, laplace, path, display=display, pair=pair, label=label)


def _save(figure, path: str | Path) -> Path:
    """Lay out, write and close a figure; the path written."""
    import matplotlib.pyplot as plt

    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
