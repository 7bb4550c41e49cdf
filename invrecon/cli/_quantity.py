"""Options that take a quantity with a unit: parse with :func:`invrecon.units.to_si`, check the sign,
and exit 2 with a message that names the option and the text given."""

from __future__ import annotations

from invrecon.cli._common import fail


def quantity(text: str, kind: str, option: str) -> float:
    """The SI magnitude of ``text``, a quantity of ``kind`` given to ``option``; exit 2 if it is none.

    A bare number is SI, as in a case file. The message reads ``--speed = '60 mps': ...`` with
    :class:`~invrecon.units.UnitError`'s reason.
    """
    from invrecon.units import UnitError, to_si

    try:
        number = float(text)
    except ValueError:
        number = None
    try:
        return to_si(text if number is None else number, kind)
    except UnitError as err:
        raise fail(f"{option} = {text!r}: {err}") from None


def positive(text: str, kind: str, option: str, what: str) -> float:
    """:func:`quantity`, which must be > 0: ``--duration = '-0.1 s': the duration must be positive``."""
    value = quantity(text, kind, option)
    if not value > 0.0:
        raise fail(f"{option} = {text!r}: {what} must be positive")
    return value


def non_negative(text: str, kind: str, option: str, what: str) -> float:
    """:func:`quantity`, which must be >= 0."""
    value = quantity(text, kind, option)
    if not value >= 0.0:
        raise fail(f"{option} = {text!r}: {what} must not be negative")
    return value


def weight(text: str, option: str = "--weight") -> float:
    """A vehicle's mass [kg] from its weight (``"4500 lbf"``, ``"4500 lb"``) or its mass (``"2041 kg"``),
    > 0."""
    return positive(text, "mass", option, "the weight")
