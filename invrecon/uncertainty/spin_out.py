"""A design of experiments on a case's spin-out: every trial simulated to rest in one batch.

Each trial of the design is the case with each factor's fields at the trial's level (see
:mod:`invrecon.uncertainty.factors`), validated by the case schema and turned into model pytrees by
:mod:`invrecon.workflows.inputs`; the trials are stacked and simulated by
:func:`invrecon.models.trajectory.rest_states` (``rest_state_forward`` for a batch), compiled once.
The responses are the rest position of the CG (x, y [m]) and the total rotation, rest heading minus
separation heading [deg] (SAE 2020-01-0639, Table 3).

Beside the effects, the gradient sensitivities: the inputs as a straight line in the coded factors
through the case, P(x) = P(case) + sum_i (x_i - x_i0) (P(high_i) - P(low_i)) / 2, where P(high_i) is
the case with factor i alone at its high level; ``jax.jacfwd`` of the responses at the case's coded
point x_0 gives dR/dx_i, and 2 dR/dx_i is the change from low to high that the linearised model
predicts, comparable with a DOE effect.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from invrecon.autodiff import forward_jacobian
from invrecon.case import Case
from invrecon.config import enable_float64
from invrecon.models.trajectory import Settings, rest_state_forward, rest_states
from invrecon.uncertainty.doe import (
    ALPHA,
    AliasStructure,
    Design,
    ResponseAnalysis,
    alias_structure,
    analyse_design,
)
from invrecon.uncertainty.factors import Factor, case_at, case_data, coded_nominal, level
from invrecon.workflows.inputs import (
    initial_state,
    scene_from_case,
    settings_from_case,
    vehicle_model,
    wheel_conditions,
)

RESPONSES = ("rest_x_m", "rest_y_m", "rotation_deg")
"""The responses of a spin-out study, with their units."""


def _responses(rest, initial):
    """The responses of spin-outs from ``initial`` to ``rest`` (rest x [m], rest y [m], rotation
    [deg] on the last axis) and whether each stopped."""
    rotation = jnp.degrees(rest.state.heading - initial.heading)
    return jnp.stack([rest.state.x, rest.state.y, rotation], axis=-1), rest.stopped


@functools.partial(jax.jit, static_argnames="settings")
def batched_responses(vehicle, wheels, scene, initial, settings: Settings):
    """The responses of a batch of spin-outs (leading axis of every leaf): rest x [m], rest y [m],
    rotation [deg], shape (trials, 3), and whether each stopped, shape (trials,)."""
    return _responses(rest_states(vehicle, wheels, scene, initial, settings), initial)


@functools.partial(jax.jit, static_argnames="settings")
def coded_responses(coded, nominal, base, slopes, settings: Settings):
    """The responses (and whether each stopped) of a batch of coded levels, shape (n, factors), with
    the inputs :func:`inputs_at` each."""
    vehicle, wheels, scene, initial = jax.vmap(lambda x: inputs_at(x, nominal, base, slopes))(coded)
    return _responses(rest_states(vehicle, wheels, scene, initial, settings), initial)


@functools.partial(jax.jit, static_argnames="settings")
def _coded_jacobian(coded, base, slopes, settings: Settings):
    def responses(x):
        vehicle, wheels, scene, initial = inputs_at(x, coded, base, slopes)
        return _responses(rest_state_forward(vehicle, wheels, scene, initial, settings), initial)[0]

    values, jacobian = forward_jacobian(responses, coded)
    return jacobian, values


@dataclasses.dataclass(frozen=True)
class SpinOutStudy:
    """A spin-out design of experiments and its analysis (responses in m, m, deg).

    Attributes
    ----------
    design, structure : the design and its alias structure.
    vehicle_id : the simulated vehicle.
    trials : each response at each trial, shape (runs,).
    stopped : whether each trial came to rest before the time limit.
    analyses : effects and ANOVA of each response.
    nominal : each response of the case itself (with the gradients; else empty).
    nominal_coded : each factor's coded level in the case (with the gradients; else empty).
    gradient_effects : 2 dR/dx_i at the case, per response and factor (the response's unit; empty
        without the gradients).
    """

    design: Design
    structure: AliasStructure
    vehicle_id: str
    trials: dict[str, np.ndarray]
    stopped: np.ndarray
    analyses: dict[str, ResponseAnalysis]
    nominal: dict[str, float]
    nominal_coded: dict[str, float]
    gradient_effects: dict[str, dict[str, float]]


def vehicle_index(case: Case, vehicle_id: str | None) -> int:
    """The index of the vehicle ``vehicle_id``, or of the first with a separation state when None."""
    for index, spec in enumerate(case.vehicles):
        if (vehicle_id is None and spec.separation is not None) or spec.id == vehicle_id:
            return index
    if vehicle_id is None:
        raise ValueError("vehicles[*].separation: no vehicle has a separation state to simulate")
    known = ", ".join(spec.id for spec in case.vehicles)
    raise ValueError(f"no vehicle with id {vehicle_id!r}; the case has {known}")


def _inputs(case: Case, index: int):
    spec = case.vehicles[index]
    return (vehicle_model(spec), wheel_conditions(spec), scene_from_case(case), initial_state(spec))


def _stack(trees):
    return jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *trees)


def trial_inputs(case: Case, factors: Sequence[Factor], design: Design, index: int):
    """The model inputs of every trial, stacked on a leading axis: (vehicle, wheels, scene, initial)
    of ``case.vehicles[index]`` with the factors (in the design's column order) at each trial's
    levels."""
    base = case_data(case)
    trials = []
    for number, row in enumerate(design.matrix, start=1):
        levels = {factor: level(factor, x) for factor, x in zip(factors, row, strict=True)}
        trials.append(_inputs(case_at(base, levels, f"trial {number}"), index))
    return _stack(trials)


def linear_inputs(case: Case, factors: Sequence[Factor], index: int):
    """The inputs as a straight line in the coded factors through the case.

    Returns ``(inputs, slopes, coded)``: the case's pytrees P(case); their derivatives
    (P(high_j) - P(low_j)) / 2 stacked on a leading axis, one per factor; and the case's coded levels
    x_0 (see :func:`invrecon.uncertainty.factors.coded_nominal`), so that
    P(x) = P(case) + sum_j (x_j - x_0j) slopes_j.
    """
    base = case_data(case)
    slopes = []
    for factor in factors:
        low = _inputs(case_at(base, {factor: factor.low}), index)
        high = _inputs(case_at(base, {factor: factor.high}), index)
        slopes.append(jax.tree_util.tree_map(lambda h, lo: (h - lo) / 2.0, high, low))
    return _inputs(case, index), _stack(slopes), jnp.asarray(coded_nominal(base, factors))


def inputs_at(coded, nominal, base, slopes):
    """The model inputs P(x) at the coded levels ``coded`` (see :func:`linear_inputs`)."""
    return jax.tree_util.tree_map(lambda b, s: b + jnp.tensordot(coded - nominal, s, axes=1), base, slopes)


def ordered_factors(design: Design, factors: Sequence[Factor]) -> list[Factor]:
    """The factors in the order of the design's columns; their names must be the same."""
    by_name = {factor.name: factor for factor in factors}
    missing = [name for name in design.factors if name not in by_name]
    extra = [name for name in by_name if name not in design.factors]
    if missing or extra:
        raise ValueError(
            f"the design's factors and the factors file differ: not in the factors file {missing}, "
            f"not in the design {extra}"
        )
    return [by_name[name] for name in design.factors]


def spin_out_study(
    case: Case,
    factors: Sequence[Factor],
    design: Design,
    vehicle_id: str | None = None,
    alpha: float = ALPHA,
    gradients: bool = True,
) -> SpinOutStudy:
    """Simulate every trial of ``design`` on ``case`` in one batch and analyse the responses.

    Parameters
    ----------
    case : the nominal case.
    factors : the factors, named as the design's columns.
    design : the coded design.
    vehicle_id : the vehicle simulated; the first with a separation state when None.
    alpha : the significance level.
    gradients : whether to compute the gradient sensitivities (a second compilation, of the
        forward-mode derivative of the batch); without them ``gradient_effects`` is empty.

    Raises
    ------
    ValueError
        When the factor names and the design differ, a field does not exist, or a trial's case breaks
        the schema.
    """
    enable_float64()
    factors = ordered_factors(design, factors)
    index = vehicle_index(case, vehicle_id)
    settings = settings_from_case(case)
    values, stopped = batched_responses(*trial_inputs(case, factors, design, index), settings=settings)
    values = np.asarray(values)
    trials = {name: values[:, j] for j, name in enumerate(RESPONSES)}
    analyses = analyse_design(design, trials, alpha)

    study = SpinOutStudy(
        design=design,
        structure=alias_structure(design),
        vehicle_id=case.vehicles[index].id,
        trials=trials,
        stopped=np.asarray(stopped),
        analyses=analyses,
        nominal={},
        nominal_coded={},
        gradient_effects={},
    )
    if not gradients:
        return study
    nominal_inputs, slopes, coded = linear_inputs(case, factors, index)
    jacobian, nominal = _coded_jacobian(coded, nominal_inputs, slopes, settings=settings)
    jacobian = np.asarray(jacobian)
    return dataclasses.replace(
        study,
        nominal={name: float(nominal[j]) for j, name in enumerate(RESPONSES)},
        nominal_coded={f.name: float(c) for f, c in zip(factors, coded, strict=True)},
        gradient_effects={
            name: {f.name: 2.0 * float(jacobian[j, i]) for i, f in enumerate(factors)}
            for j, name in enumerate(RESPONSES)
        },
    )
