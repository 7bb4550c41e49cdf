"""Fitting model coefficients to test data: CRASH3 crush coefficients from barrier tests."""

from invrecon.calibration.crush import CrushFit, CrushFitError, fit_crush_coefficients, fit_to_json

__all__ = ["CrushFit", "CrushFitError", "fit_crush_coefficients", "fit_to_json"]
