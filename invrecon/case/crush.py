"""Crush evidence in case files (``[vehicles.crush]``).

The table holds what a reconstructionist measures on a damaged vehicle: the face, the damage width
and its offset, 2, 4 or 6 equally spaced depths, optionally the principal direction of force, and
the crush stiffness (A, B and optionally G) or a stiffness class from ``priors/``. See
docs/case-files.md (section "Crush evidence") and docs/crush.md; the damage analysis of a case is
:mod:`invrecon.workflows.damage`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from invrecon.case._base import Direction, Fraction, Length, OnVehicle, Strict, bounded
from invrecon.data.priors import crush_stiffness_prior
from invrecon.validation import (
    CRUSH_B_RANGE,
    FACE_NORMAL_DIRECTION,
    MAX_CRUSH_A,
    MAX_CRUSH_G,
    REVISED_ECF_FRICTION,
    correction_angle,
    validate_correction_angle,
    validate_crush_depths,
    validate_damage_width,
)

_A = bounded("force_per_width", 0.0, MAX_CRUSH_A, above=True)
_B = bounded("stiffness_per_width", *CRUSH_B_RANGE)
_G = bounded("force", 0.0, MAX_CRUSH_G)


class StiffnessSpec(Strict):
    """CRASH3 crush coefficients of the damaged face: A [N/m], B [N/m^2], G [N] (default A^2/2B)."""

    A: _A
    B: _B
    G: _G | None = None


class CrushEvidence(Strict):
    """Measured crush of one vehicle (seed 001, eqs. 1 to 6, 33 to 36)."""

    side: Literal["front", "rear", "left", "right"]
    width: Length
    offset: OnVehicle = 0.0
    depths: list[Length]
    energy_correction: Literal["crash3", "revised"] = "crash3"
    friction: Fraction = REVISED_ECF_FRICTION
    pdof: Direction | None = None
    stiffness: StiffnessSpec | None = None
    stiffness_class: Annotated[str | int | None, Field(alias="class")] = None

    @field_validator("width")
    @classmethod
    def _width_positive(cls, value: float) -> float:
        validate_damage_width(value)
        return value

    @field_validator("depths")
    @classmethod
    def _profile(cls, values: list[float]) -> list[float]:
        validate_crush_depths(values)
        return values

    @field_validator("pdof")
    @classmethod
    def _within_correction_limit(cls, value: float | None, info: ValidationInfo):
        side = info.data.get("side")
        if value is not None and side is not None:
            validate_correction_angle(
                correction_angle(value, side), info.data.get("energy_correction", "crash3")
            )
        return value

    @model_validator(mode="after")
    def _one_stiffness(self) -> CrushEvidence:
        if (self.stiffness is None) == (self.stiffness_class is None):
            raise ValueError(
                "give the crush stiffness as stiffness = {A, B} or as a class (such as "
                "class = 3 for CRASH3 category 3), exactly one of the two"
            )
        if self.stiffness_class is not None:
            try:
                crush_stiffness_prior(self.stiffness_class, self.side)
            except ValueError as err:
                raise ValueError(f"class: {err}") from None
        return self

    def coefficients(self) -> tuple[float, float, float]:
        """A [N/m], B [N/m^2], G [N] of the damaged face."""
        if self.stiffness is not None:
            A, B = self.stiffness.A, self.stiffness.B
            G = self.stiffness.G if self.stiffness.G is not None else A**2 / (2 * B)
            return A, B, G
        prior = crush_stiffness_prior(self.stiffness_class, self.side)
        return prior.A, prior.B, prior.G

    def principal_direction(self) -> float:
        """The PDOF [rad]: as given, or normal to the damaged face."""
        return self.pdof if self.pdof is not None else FACE_NORMAL_DIRECTION[self.side]
