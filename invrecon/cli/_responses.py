"""The responses of a spin-out study (``invrecon doe``, ``invrecon sweep``) in a unit system: their
names for people, and the size of the display unit in the response's own unit (m, m, deg)."""

from __future__ import annotations

from invrecon.units import DEGREE

_RESPONSES = {
    "rest_x_m": ("rest x", "length", 1.0),
    "rest_y_m": ("rest y", "length", 1.0),
    "rotation_deg": ("rotation", "angle", DEGREE),
}
"""Each response of :data:`invrecon.uncertainty.spin_out.RESPONSES`: its title, its quantity kind and
the size of its own unit in SI."""


def response_unit(units, name: str) -> tuple[str, str, float]:
    """``(title, label, size)`` of the response ``name`` in ``units``: ``value / size`` is a value of the
    response (or a difference of two, as an effect) in the unit ``label``."""
    title, kind, own = _RESPONSES[name]
    return title, units.label(kind), units.unit(kind).size / own


def plot_units(units, names) -> dict[str, tuple[str, float]]:
    """The axis label (``"rest x [ft]"``) and display size of each response, for the plots."""
    shown = {name: response_unit(units, name) for name in names}
    return {name: (f"{title} [{label}]", size) for name, (title, label, size) in shown.items()}
