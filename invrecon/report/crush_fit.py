"""Figures of crush-coefficient fits: delta-V against residual crush with the fitted line."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.stats import t as student_t

from invrecon.calibration.crush import CrushFit
from invrecon.units import KILOMETRE_PER_HOUR, MILLIMETRE


def plot_crush_fits(fits: Sequence[CrushFit], path: str | Path) -> None:
    """Delta-V against mean residual crush with the fitted line and its 95% band (seed 001, Fig. 18).

    One panel per fit: the tests' speeds corrected to the standard mass and width, the line
    b0 + b1 C, and the 95% confidence band of the line from the covariance of (b0, b1) with a
    Student-t quantile (none when the fit has no residual degrees of freedom).
    """
    count = len(fits)
    cols = min(count, 3)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 4 * rows), squeeze=False)
    for ax, fit in zip(axes.flat, fits, strict=False):
        top = 1.15 * max(float(np.max(fit.mean_crush)), 0.05)
        c = np.linspace(0.0, top, 200)
        line = fit.b0 + fit.b1 * c
        kmh, mm = KILOMETRE_PER_HOUR, MILLIMETRE
        ax.plot(fit.mean_crush / mm, fit.corrected_speed / kmh, "o", label="tests")
        ax.plot(c / mm, line / kmh, "-", label=f"{fit.intercept} intercept")
        if fit.dof > 0 and np.all(np.isfinite(fit.covariance_b)):
            design = np.stack([np.ones_like(c), c], axis=1)
            half = student_t.ppf(0.975, fit.dof) * np.sqrt(
                np.einsum("ij,jk,ik->i", design, fit.covariance_b, design)
            )
            ax.fill_between(c / mm, (line - half) / kmh, (line + half) / kmh, alpha=0.25,
                            label="95% band")  # fmt: skip
        ax.set_xlim(0.0, top / mm)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("mean residual crush [mm]")
        ax.set_ylabel(f"barrier speed at {fit.test_mass:.0f} kg [km/h]")
        ax.set_title(fit.vehicle, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
