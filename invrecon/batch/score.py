"""Scoring a synthetic set's results: impact-speed errors against the truth, interval coverage.

Over the rows of a results folder (:func:`invrecon.batch.results.read_results`): a case counts as
solved where its status is ``solved`` and its optimum fits the evidence (``fit_ok``: no weighted
residual beyond ``invrecon.inverse.problem.LARGE_RESIDUAL``, the rule by which ``invrecon solve``
exits 1); one that did not converge, converged to a point that does not fit (a ``misfit``: another
basin, away from the answer) or failed counts as failed. Each
solved case with a recorded truth gives two impact-speed estimates (one per vehicle), each with its
error ``100 (estimate - truth) / truth`` [%] and, where the method gives a 95 % interval, whether
the interval holds the truth. The coverage is the fraction of those estimates whose interval holds
the truth (the inverse reconstruction promises about 0.95: docs/inverse.md).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class Score:
    """The score of a results set (errors in per cent of the true impact speed).

    ``coverage_95`` is the fraction of the solved cases' impact-speed estimates whose 95 % interval
    holds the truth, over those with an interval (None where none has one); ``worst`` the cases with the
    largest absolute error of either speed, largest first, as (case, name, vehicle id, error [%]);
    ``misfits`` the cases that converged to a point that does not fit the evidence, as (case, name).
    """

    cases: int
    solved: int
    not_converged: int
    misfit: int
    errors: int
    estimates: int
    intervals: int
    coverage_95: float | None
    median_abs_error_pct: float | None
    p90_abs_error_pct: float | None
    mean_error_pct: float | None
    worst: tuple[tuple[str, str, str, float], ...]
    misfits: tuple[tuple[str, str], ...] = ()

    @property
    def failed(self) -> int:
        """Cases that did not converge, converged to a misfit, or failed."""
        return self.not_converged + self.misfit + self.errors

    def as_dict(self) -> dict[str, Any]:
        """The score as JSON-ready values."""
        return {
            "cases": self.cases,
            "solved": self.solved,
            "failed": self.failed,
            "not_converged": self.not_converged,
            "misfit": self.misfit,
            "errors": self.errors,
            "estimates": self.estimates,
            "intervals": self.intervals,
            "coverage_95": self.coverage_95,
            "median_abs_error_pct": self.median_abs_error_pct,
            "p90_abs_error_pct": self.p90_abs_error_pct,
            "mean_error_pct": self.mean_error_pct,
            "worst": [
                {"case": case, "name": name, "vehicle": vehicle, "error_pct": error}
                for case, name, vehicle, error in self.worst
            ],
            "misfits": [{"case": case, "name": name} for case, name in self.misfits],
        }


def score_results(rows: list[dict[str, Any]], worst: int = 5) -> Score:
    """Score result rows (:data:`invrecon.batch.results.COLUMNS`) against their recorded truth.

    Parameters
    ----------
    rows : one row per case.
    worst : how many of the worst cases (and of the misfits) to name.

    Raises
    ------
    ValueError
        When solved cases are there but none records a truth (not a synthetic set).
    """
    converged = [row for row in rows if row["status"] == "solved"]
    solved = [row for row in converged if row.get("fit_ok") is not False]
    misfits = [(row["case"], row.get("name") or "") for row in converged if row.get("fit_ok") is False]
    errors, covered, by_case = [], [], []
    truths = 0
    for row in solved:
        case_errors = []
        for number in (1, 2):
            prefix = f"vehicle_{number}"
            truth, value = row[f"{prefix}_true_impact_speed_mps"], row[f"{prefix}_impact_speed_mps"]
            if truth is None or value is None:
                continue
            truths += 1
            error = 100.0 * (value - truth) / truth
            errors.append(error)
            case_errors.append((abs(error), error, row[f"{prefix}_id"]))
            lo, hi = row[f"{prefix}_impact_speed_lo_mps"], row[f"{prefix}_impact_speed_hi_mps"]
            if lo is not None and hi is not None:
                covered.append(lo <= truth <= hi)
        if case_errors:
            _, error, vehicle = max(case_errors)
            by_case.append((row["case"], row.get("name") or "", vehicle, error))
    if solved and not truths:
        raise ValueError("no solved case records a truth ([solve.truth]): score is for synthetic sets")
    absolute = np.abs(np.asarray(errors))
    by_case.sort(key=lambda item: -abs(item[3]))
    return Score(
        cases=len(rows),
        solved=len(solved),
        not_converged=sum(1 for row in rows if row["status"] == "not_converged"),
        misfit=len(misfits),
        errors=sum(1 for row in rows if row["status"] == "failed"),
        estimates=len(errors),
        intervals=len(covered),
        coverage_95=float(np.mean(covered)) if covered else None,
        median_abs_error_pct=float(np.median(absolute)) if errors else None,
        p90_abs_error_pct=float(np.percentile(absolute, 90)) if errors else None,
        mean_error_pct=float(np.mean(errors)) if errors else None,
        worst=tuple(by_case[:worst]),
        misfits=tuple(misfits[:worst]),
    )
