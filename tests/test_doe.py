"""Two-level designs of experiments: alias structure, effects, ANOVA, and the seed 002 study."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from typer.testing import CliRunner

from invrecon.case import load_case
from invrecon.cli import app
from invrecon.uncertainty import (
    alias_structure,
    analyse_response,
    fractional_factorial,
    full_factorial,
    generated_design,
    read_design,
    read_factors,
)
from invrecon.uncertainty.factors import case_data, coded_nominal

ROOT = Path(__file__).resolve().parents[1]
ACCORD = ROOT / "cases" / "sae_2020_0639_accord_nominal.toml"
FACTORS = ROOT / "cases" / "sae_2020_0639_doe_factors.toml"
CORRECTED = ROOT / "data" / "doe" / "doe_2020-01-0639_design_corrected.csv"
AS_PRINTED = ROOT / "data" / "doe" / "doe_2020-01-0639_design_as_printed.csv"
RESPONSES = ("rest_x_m", "rest_y_m", "rotation_deg")


def test_corrected_seed_design_is_an_orthogonal_resolution_iv_design():
    design = read_design(CORRECTED)
    structure = alias_structure(design)
    assert (design.runs, len(design.factors)) == (32, 11)
    assert structure.resolution == 4
    assert structure.orthogonal
    # a 2^(11-6) design: 2^6 - 1 words; 11 main effects, 15 two-factor chains, 5 left for higher orders
    assert len(structure.words) == 63
    assert len(structure.chains) == 15
    assert all(len(alias.strip("+-").split(":")) == 3 for alias in structure.aliases["road_drag"])


def test_printed_seed_design_is_flagged_not_orthogonal():
    design = read_design(AS_PRINTED)
    structure = alias_structure(design)
    assert not structure.orthogonal
    corrected = read_design(CORRECTED)
    differ = np.argwhere(design.matrix != corrected.matrix)
    assert differ.tolist() == [[30, design.factors.index("steer_angle")]]
    # no word of the printed design contains the steering column: its products are not constant
    steer = design.factors.index("steer_angle")
    assert all(steer not in word.factors for word in structure.words)


def test_generators_give_their_resolution():
    names = [f"f{i}" for i in range(7)]
    saturated = fractional_factorial(names, "a b c ab ac bc abc")
    assert alias_structure(saturated).resolution == 3
    assert alias_structure(saturated).aliases["f0"][0] == "+f1:f3"
    half = fractional_factorial(names[:5], "a b c d abcd")
    assert alias_structure(half).resolution == 5
    assert alias_structure(full_factorial(names[:3])).resolution is None
    eleven = generated_design([f"f{i}" for i in range(11)])
    assert eleven.runs == 32
    assert alias_structure(eleven).resolution >= 4


def test_planted_effects_are_recovered_exactly():
    design = read_design(CORRECTED)
    structure = alias_structure(design)
    coefficients = np.linspace(-2.0, 3.0, len(design.factors))
    chain = next(iter(structure.chains))
    first, second = (design.factors.index(f) for f in chain.split(":"))
    response = 7.0 + design.matrix @ coefficients + 1.25 * design.matrix[:, first] * design.matrix[:, second]
    analysis = analyse_response(design, response, structure)
    for name, b in zip(design.factors, coefficients, strict=True):
        assert analysis.effects[name] == pytest.approx(2.0 * b, abs=1e-12)
    assert analysis.interactions[chain] == pytest.approx(2.5, abs=1e-12)
    others = [c for c in structure.chains if c != chain]
    assert max(abs(analysis.interactions[c]) for c in others) < 1e-12
    assert analysis.mean == pytest.approx(7.0)


def _lstsq_p_values(X, y):
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    dof = X.shape[0] - X.shape[1]
    sigma2 = np.sum((y - X @ beta) ** 2) / dof
    se = np.sqrt(sigma2 * np.diag(np.linalg.inv(X.T @ X)))
    return beta, 2.0 * stats.t.sf(np.abs(beta / se), dof), dof


def test_p_values_agree_with_an_independent_least_squares():
    design = read_design(CORRECTED)
    structure = alias_structure(design)
    rng = np.random.default_rng(3)
    response = 2.0 + design.matrix @ rng.normal(0.0, 1.0, 11) + rng.normal(0.0, 0.5, design.runs)
    analysis = analyse_response(design, response, structure)
    chains = [
        np.prod(design.matrix[:, [design.factors.index(f) for f in c.split(":")]], axis=1)
        for c in structure.chains
    ]
    X = np.column_stack([np.ones(design.runs), design.matrix, *chains])
    beta, p, dof = _lstsq_p_values(X, response)
    assert not analysis.pooled
    assert analysis.residual_dof == dof == 5
    np.testing.assert_allclose([analysis.p_values[f] for f in design.factors], p[1:12], rtol=1e-9)
    np.testing.assert_allclose(
        [analysis.interaction_p_values[c] for c in structure.chains], p[12:], rtol=1e-9
    )
    np.testing.assert_allclose([analysis.effects[f] for f in design.factors], 2.0 * beta[1:12], rtol=1e-12)


def test_saturated_model_pools_the_interactions():
    names = ["a", "b", "c", "d"]
    design = fractional_factorial(names, "a b c abc")
    response = np.array([3.1, 4.0, 2.2, 5.9, 1.0, 0.3, 2.8, 4.4])
    analysis = analyse_response(design, response)
    X = np.column_stack([np.ones(design.runs), design.matrix])
    _, p, dof = _lstsq_p_values(X, response)
    assert analysis.pooled
    assert analysis.residual_dof == dof == 3
    assert analysis.interaction_p_values == {}
    np.testing.assert_allclose([analysis.p_values[f] for f in names], p[1:], rtol=1e-9)


def test_main_effects_only_saturated_design_is_refused():
    design = fractional_factorial([f"f{i}" for i in range(7)], "a b c ab ac bc abc")
    with pytest.raises(ValueError, match="no residual degree of freedom"):
        analyse_response(design, np.arange(8.0))


def test_design_file_with_a_bad_level_names_the_line(tmp_path):
    path = tmp_path / "design.csv"
    path.write_text("trial,a,b\n1,-1,1\n2,1,0\n3,1,1\n")
    with pytest.raises(ValueError, match="line 3: levels must be -1 or \\+1"):
        read_design(path)


def test_factors_file_matches_the_design_header_and_the_case():
    factors = read_factors(FACTORS)
    assert [f.name for f in factors] == list(read_design(CORRECTED).factors)
    coded = dict(
        zip([f.name for f in factors], coded_nominal(case_data(load_case(ACCORD)), factors), strict=True)
    )
    assert coded["aero_drag"] == -1.0
    for name in ("lat_stiffness", "long_stiffness", "weight", "yaw_inertia", "road_drag", "steer_angle"):
        assert coded[name] == pytest.approx(0.0, abs=1e-12)
    # 21.13 in is 1.7608 ft, and the separation state is printed to 0.01 ft/s and deg/s
    assert all(abs(value) < 0.02 for name, value in coded.items() if name != "aero_drag")


@pytest.fixture(scope="module")
def accord_study():
    from invrecon.uncertainty.spin_out import spin_out_study

    return spin_out_study(load_case(ACCORD), read_factors(FACTORS), read_design(CORRECTED), gradients=False)


def test_every_trial_comes_to_rest(accord_study):
    assert accord_study.stopped.all()
    assert set(accord_study.trials) == set(RESPONSES)


@pytest.mark.parametrize("response", RESPONSES)
def test_tire_road_drag_is_the_most_significant_factor(accord_study, response):
    """Seed 002: tire-road drag is the most significant factor for all three responses, in all four
    programs."""
    analysis = accord_study.analyses[response]
    assert analysis.most_significant == "road_drag"
    assert analysis.p_values["road_drag"] < 1e-3


@pytest.mark.parametrize("response", ["rest_y_m", "rotation_deg"])
def test_rest_y_and_rotation_are_insensitive_to_tire_stiffness(accord_study, response):
    analysis = accord_study.analyses[response]
    for factor in ("lat_stiffness", "long_stiffness"):
        assert factor not in analysis.significant
        assert analysis.p_values[factor] > 0.2


def test_doe_json_has_the_keys_of_the_issue(accord_study, tmp_path):
    picture = tmp_path / "doe.png"
    result = CliRunner().invoke(
        app,
        [
            "doe",
            str(ACCORD),
            "--factors",
            str(FACTORS),
            "--design",
            str(CORRECTED),
            "--json",
            "--no-gradients",
            "--plot",
            str(picture),
        ],
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert set(payload["responses"]) == set(RESPONSES)
    for name in RESPONSES:
        entry = payload["responses"][name]
        assert set(entry["effects"]) == set(entry["p_values"]) == set(payload["design"]["factors"])
        assert entry["significant"][0] == entry["most_significant"] == "road_drag"
        assert entry["effects"]["road_drag"] == pytest.approx(
            accord_study.analyses[name].effects["road_drag"]
        )
    assert payload["design"]["resolution"] == 4
    assert payload["design"]["orthogonal"] is True
    assert "+lat_stiffness:long_stiffness:weight" in payload["design"]["aliases"]["road_drag"]
    assert picture.stat().st_size > 0


def test_doe_with_a_factor_the_design_lacks_exits_2(tmp_path):
    design = tmp_path / "design.csv"
    rows = ["a,road_drag"] + [",".join(map(str, r)) for r in itertools.product((-1, 1), repeat=2)]
    design.write_text("\n".join(rows) + "\n")
    result = CliRunner().invoke(
        app, ["doe", str(ACCORD), "--factors", str(FACTORS), "--design", str(design), "--json"]
    )
    assert result.exit_code == 2
    assert "not in the factors file ['a']" in result.output


def test_linear_inputs_of_the_gradients_reach_every_trial_exactly():
    """The straight line P(x) that the gradient sensitivities and the sweep differentiate passes
    through the validated case of every trial: the seed study's fields enter the pytrees linearly
    (the aerodynamic areas and arm too, at the corners -1 and +1)."""
    import jax

    from invrecon.uncertainty.spin_out import inputs_at, linear_inputs, ordered_factors, trial_inputs

    case, design = load_case(ACCORD), read_design(CORRECTED)
    factors = ordered_factors(design, read_factors(FACTORS))
    nominal, slopes, coded = linear_inputs(case, factors, 0)
    trials = trial_inputs(case, factors, design, 0)
    for i in (0, 7, 30):
        line = inputs_at(design.matrix[i], coded, nominal, slopes)
        trial = jax.tree_util.tree_map(lambda leaf, i=i: leaf[i], trials)
        for a, b in zip(jax.tree_util.tree_leaves(line), jax.tree_util.tree_leaves(trial), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
