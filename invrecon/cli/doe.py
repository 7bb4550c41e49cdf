"""``invrecon doe CASE --factors FACTORS.toml``: a two-level design of experiments on the spin-out, with
the Sobol' indices on request (``--sobol N``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import Progress
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    PlotOption,
    SpinOutVehicleOption,
    UnitsOption,
    check_image,
    fail,
    finite,
    print_json,
    read_case,
    read_units,
    stderr,
    stdout,
    warn,
    writing,
)
from invrecon.cli._responses import plot_units, response_unit

FactorsOption = Annotated[
    Path,
    typer.Option(
        "--factors",
        help="Factors file (TOML): each factor's case field and its low and high levels.",
        show_default=False,
    ),
]
DesignOption = Annotated[
    Path | None,
    typer.Option(
        "--design",
        help="Design (CSV of -1/+1 columns headed by the factor names); generated (resolution IV or "
        "better) when not given.",
    ),
]
SobolOption = Annotated[
    int | None,
    typer.Option(
        "--sobol",
        help="Add the Sobol' indices S1 and ST of each response, each value factor uniform over its range, "
        "from N base samples (a power of 2, at least 16; N (k + 2) spin-outs for k factors).",
        show_default=False,
    ),
]


def doe(
    case: CaseArgument,
    factors: FactorsOption,
    design: DesignOption = None,
    json_output: JsonOption = False,
    plot: PlotOption = None,
    vehicle: SpinOutVehicleOption = None,
    gradients: Annotated[
        bool,
        typer.Option("--gradients/--no-gradients", help="Add the JAX gradient sensitivities at the case."),
    ] = True,
    units: UnitsOption = "us",
    sobol: SobolOption = None,
) -> None:
    """Run a two-level design of experiments on the spin-out: effects, ANOVA, aliases, gradients and,
    with --sobol, Sobol' indices."""
    system = read_units(units)
    if plot is not None:
        check_image(plot)
    if sobol is not None:
        from invrecon.uncertainty.sobol import check_base_samples

        try:
            check_base_samples(sobol, "--sobol")
        except ValueError as err:
            raise fail(str(err)) from None
    from invrecon.uncertainty.doe import ALPHA, generated_design, read_design
    from invrecon.uncertainty.factors import read_factors
    from invrecon.uncertainty.spin_out import RESPONSES, spin_out_study

    spec = read_case(case)
    try:
        factor_list = read_factors(factors)
        chosen = generated_design([f.name for f in factor_list]) if design is None else read_design(design)
        study = spin_out_study(spec, factor_list, chosen, vehicle_id=vehicle, gradients=gradients)
        sobol_result = None if sobol is None else _spin_out_sobol(spec, factor_list, sobol, vehicle)
    except (OSError, ValueError) as err:
        raise fail(str(err)) from None
    structure = study.structure
    if not structure.orthogonal:
        warn("the design is not orthogonal: its effects are correlated (least-squares estimates)")
    if not study.stopped.all():
        late = [int(i) + 1 for i in (~study.stopped).nonzero()[0]]
        warn(f"trials {late} reached the time limit before rest")
    if sobol_result is not None and not sobol_result.stopped.all():
        late = int((~sobol_result.stopped).sum())
        warn(f"{late} of {sobol_result.stopped.size} Sobol' spin-outs reached the time limit before rest")
    responses: dict[str, Any] = {}
    for name in RESPONSES:
        analysis = study.analyses[name]
        entry: dict[str, Any] = {
            "effects": {f: finite(v) for f, v in analysis.effects.items()},
            "p_values": {f: finite(p) for f, p in analysis.p_values.items()},
            "significant": analysis.significant,
            "most_significant": analysis.most_significant,
            "mean": finite(analysis.mean),
            "interactions": {c: finite(v) for c, v in analysis.interactions.items()},
            "interaction_p_values": {c: finite(p) for c, p in analysis.interaction_p_values.items()},
            "residual_dof": analysis.residual_dof,
            "interactions_pooled": analysis.pooled,
            "trials": [finite(v) for v in study.trials[name]],
        }
        if gradients:
            entry["gradient_effects"] = {f: finite(v) for f, v in study.gradient_effects[name].items()}
            entry["nominal"] = finite(study.nominal[name])
        if sobol_result is not None:
            indices = sobol_result.indices
            entry["sobol"] = {
                key: {f: finite(v) for f, v in table[name].items()}
                for key, table in (
                    ("S1", indices.first_order),
                    ("S1_conf", indices.first_order_conf),
                    ("ST", indices.total_order),
                    ("ST_conf", indices.total_order_conf),
                )
            }
        responses[name] = entry
    payload = {
        "vehicle": study.vehicle_id,
        "design": {
            "runs": chosen.runs,
            "factors": list(chosen.factors),
            "generated": design is None,
            "resolution": structure.resolution,
            "orthogonal": structure.orthogonal,
            "defining_relation": [w.name(chosen.factors) for w in structure.words],
            "aliases": structure.aliases,
            "interaction_chains": structure.chains,
        },
        "alpha": ALPHA,
        "responses": responses,
        "stopped": [bool(s) for s in study.stopped],
    }
    if gradients:
        payload["nominal_coded"] = {f: finite(v) for f, v in study.nominal_coded.items()}
    if sobol_result is not None:
        payload["sobol"] = {
            "base_samples": sobol_result.indices.base_samples,
            "evaluations": sobol_result.indices.evaluations,
            "left_out": list(sobol_result.left_out),
        }
    if plot is not None:
        from invrecon.uncertainty.plots import plot_effects

        with writing(plot, "--plot"):
            plot_effects(
                chosen,
                study.trials,
                study.analyses,
                plot,
                study.gradient_effects or None,
                plot_units(system, study.trials),
            )
    if json_output:
        print_json(payload)
        return
    resolution = structure.resolution
    stdout.print(
        f"{chosen.runs} trials, {len(chosen.factors)} factors, resolution "
        f"{resolution if resolution is not None else 'full'}, "
        f"{'orthogonal' if structure.orthogonal else 'NOT orthogonal'}"
    )
    labels = []
    for name in RESPONSES:
        analysis = study.analyses[name]
        title, label, size = response_unit(system, name)
        labels.append(label)
        table = Table(
            title=f"{title} ({label}): effects (low to high); most significant {analysis.most_significant}"
        )
        columns = (
            "factor",
            "effect",
            "p",
            *(("gradient",) if gradients else ()),
            *(("S1", "ST") if sobol_result is not None else ()),
        )
        for column in columns:
            table.add_column(column, justify="left" if column == "factor" else "right")
        for factor in chosen.factors:
            star = " *" if factor in analysis.significant else ""
            effect = analysis.effects[factor] / size
            cells = [factor, f"{effect:.3f}{star}", f"{analysis.p_values[factor]:.2g}"]
            if gradients:
                cells.append(f"{study.gradient_effects[name][factor] / size:.3f}")
            if sobol_result is not None:
                cells.extend(_sobol_cells(sobol_result.indices, name, factor))
            table.add_row(*cells)
        stdout.print(table)
    stdout.print(f"* p < {ALPHA}; effects in the response's unit ({', '.join(labels)})")
    if sobol_result is not None:
        indices = sobol_result.indices
        left_out = (
            f"; left out (tables, as in the case): {', '.join(sobol_result.left_out)}"
            if sobol_result.left_out
            else ""
        )
        stdout.print(
            f"S1, ST: Sobol' indices, each value factor uniform from low to high, {indices.base_samples} "
            f"base samples, {indices.evaluations} spin-outs; +- at {indices.confidence:.0%}{left_out}"
        )
    if plot is not None:
        stdout.print(f"effects plot written to {plot}")


def _spin_out_sobol(case, factors, base_samples: int, vehicle: str | None):
    """The Sobol' indices of the spin-out (:func:`invrecon.uncertainty.sobol.spin_out_sobol`), with a
    progress bar on a terminal."""
    from invrecon.uncertainty.sobol import spin_out_sobol

    total = base_samples * (sum(not f.is_table for f in factors) + 2)
    with Progress(console=stderr, transient=True, disable=not stderr.is_terminal) as bar:
        task = bar.add_task("Sobol' spin-outs", total=total)
        return spin_out_sobol(
            case,
            factors,
            base_samples,
            vehicle_id=vehicle,
            progress=lambda done: bar.update(task, completed=done),
        )


def _sobol_cells(indices, response: str, factor: str) -> list[str]:
    """The S1 and ST cells of a factor, with their confidence half-widths; a dash for one left out."""
    if factor not in indices.inputs:
        return ["-", "-"]
    return [
        f"{indices.first_order[response][factor]:.3f} +- {indices.first_order_conf[response][factor]:.3f}",
        f"{indices.total_order[response][factor]:.3f} +- {indices.total_order_conf[response][factor]:.3f}",
    ]
