"""``invrecon doe CASE --factors FACTORS.toml``: a two-level design of experiments on the spin-out."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from invrecon.cli._common import (
    CaseArgument,
    JsonOption,
    PlotOption,
    SpinOutVehicleOption,
    UnitsOption,
    fail,
    finite,
    print_json,
    read_case,
    read_units,
    stdout,
    warn,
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
) -> None:
    """Run a two-level design of experiments on the spin-out: effects, ANOVA, aliases, gradients."""
    system = read_units(units)
    from invrecon.uncertainty.doe import ALPHA, generated_design, read_design
    from invrecon.uncertainty.factors import read_factors
    from invrecon.uncertainty.spin_out import RESPONSES, spin_out_study

    spec = read_case(case)
    try:
        factor_list = read_factors(factors)
        chosen = generated_design([f.name for f in factor_list]) if design is None else read_design(design)
        study = spin_out_study(spec, factor_list, chosen, vehicle_id=vehicle, gradients=gradients)
    except (OSError, ValueError) as err:
        raise fail(str(err)) from None
    structure = study.structure
    if not structure.orthogonal:
        warn("the design is not orthogonal: its effects are correlated (least-squares estimates)")
    if not study.stopped.all():
        late = [int(i) + 1 for i in (~study.stopped).nonzero()[0]]
        warn(f"trials {late} reached the time limit before rest")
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
    if plot is not None:
        from invrecon.uncertainty.plots import plot_effects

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
        for column in ("factor", "effect", "p", *(("gradient",) if gradients else ())):
            table.add_column(column, justify="left" if column == "factor" else "right")
        for factor in chosen.factors:
            star = " *" if factor in analysis.significant else ""
            effect = analysis.effects[factor] / size
            cells = [factor, f"{effect:.3f}{star}", f"{analysis.p_values[factor]:.2g}"]
            if gradients:
                cells.append(f"{study.gradient_effects[name][factor] / size:.3f}")
            table.add_row(*cells)
        stdout.print(table)
    stdout.print(f"* p < {ALPHA}; effects in the response's unit ({', '.join(labels)})")
    if plot is not None:
        stdout.print(f"effects plot written to {plot}")
