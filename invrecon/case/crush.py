"""Crush evidence in case files (``[vehicles.crush]``).

The table holds what a reconstructionist measures on a damaged vehicle: the face, the damage width
and its offset, 2, 4 or 6 equally spaced depths (and the end of the face at which C1 lies),
optionally the principal direction of force, and the crush stiffness (A, B and optionally G) or a
stiffness class from ``priors/``. The ``[damage]`` table holds the restitution of the damage
analysis. See docs/case-files.md (section "Crush evidence") and docs/crush.md; the damage analysis
of a case is :mod:`invrecon.workflows.damage`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from invrecon.case._base import Direction, Fraction, Length, Number, OnVehicle, Strict, bounded
from invrecon.data.priors import crush_stiffness_prior
from invrecon.validation import (
    CRUSH_B_RANGE,
    FACE_NAMES,
    FACE_NORMAL_DIRECTION,
    MAX_CRUSH_A,
    MAX_CRUSH_G,
    PROFILE_ENDS,
    REVISED_ECF_FRICTION,
    correction_angle,
    measured_depths,
    validate_crush_depths,
    validate_damage_width,
    validate_pdof_on_face,
    validate_restitution,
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
    """Measured crush of one vehicle (seed 001, eqs. 1 to 6, 33 to 36).

    ``depths`` are as written, C1 first, less any trailing ``"not measured"`` (a 2- or 4-point
    profile written as six values); ``c1_end`` says at which end of the face C1 lies (default: the
    left end of the front or rear, the front end of a side), and :meth:`model_depths` gives the
    profile in the models' order. ``moment_arm`` says where the principal force acts for the moment
    arm: through the damage centroid (CRASH3) or through the impact centre of ``[impact]``.
    """

    side: Literal["front", "rear", "left", "right"]
    width: Length
    offset: OnVehicle = 0.0
    depths: list[Length]
    c1_end: Literal["left", "right", "front", "rear"] | None = None
    energy_correction: Literal["crash3", "revised"] = "crash3"
    friction: Fraction = REVISED_ECF_FRICTION
    pdof: Direction | None = None
    moment_arm: Literal["centroid", "impact_centre"] = "centroid"
    stiffness: StiffnessSpec | None = None
    stiffness_class: Annotated[str | int | None, Field(alias="class")] = None

    @field_validator("width")
    @classmethod
    def _width_positive(cls, value: float) -> float:
        validate_damage_width(value)
        return value

    @field_validator("depths", mode="before")
    @classmethod
    def _drop_not_measured(cls, values: object) -> object:
        return measured_depths(values) if isinstance(values, list) else values

    @field_validator("depths")
    @classmethod
    def _profile(cls, values: list[float]) -> list[float]:
        validate_crush_depths(values)
        return values

    @field_validator("c1_end")
    @classmethod
    def _end_of_the_face(cls, value: str | None, info: ValidationInfo) -> str | None:
        side = info.data.get("side")
        if value is not None and side is not None and value not in PROFILE_ENDS[side]:
            first, other = PROFILE_ENDS[side]
            raise ValueError(
                f"the {FACE_NAMES[side]} has no {value} end; on the {FACE_NAMES[side]}, C1 lies at the "
                f"{first!r} end (the default) or the {other!r} end"
            )
        return value

    @field_validator("pdof")
    @classmethod
    def _pushes_on_the_face(cls, value: float | None, info: ValidationInfo) -> float | None:
        side = info.data.get("side")
        if value is not None and side is not None:
            validate_pdof_on_face(correction_angle(value, side), side)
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

    def first_end(self) -> str:
        """The end of the face at which C1 lies: ``c1_end``, or the default for the side."""
        return self.c1_end if self.c1_end is not None else PROFILE_ENDS[self.side][0]

    def model_depths(self) -> list[float]:
        """The depths [m] in the order of :mod:`invrecon.models.crush`: C1 at the left end of the
        front or rear, at the front end of a side (reversed when ``c1_end`` is the other end)."""
        if self.first_end() == PROFILE_ENDS[self.side][0]:
            return list(self.depths)
        return list(reversed(self.depths))

    def principal_direction(self) -> float:
        """The PDOF [rad]: as given, or normal to the damaged face."""
        return self.pdof if self.pdof is not None else FACE_NORMAL_DIRECTION[self.side]


class DamageSection(Strict):
    """The ``[damage]`` table: settings of the damage analysis (``invrecon crush``) of the case."""

    restitution: Number = 0.0

    @field_validator("restitution")
    @classmethod
    def _restitution_range(cls, value: float) -> float:
        validate_restitution(value)
        return value
