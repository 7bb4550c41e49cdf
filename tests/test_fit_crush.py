"""Reading barrier tests (invrecon.data.nhtsa) and fitting crush coefficients (invrecon.calibration)."""

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from invrecon.calibration import crush as crushfit
from invrecon.calibration.crush import CrushFitError, fit_crush_coefficients
from invrecon.data import nhtsa
from invrecon.data.nhtsa import BarrierTest, BarrierTestError
from invrecon.models import crush
from invrecon.units import KILOMETRE_PER_HOUR, MPH

ROOT = Path(__file__).resolve().parents[1]
NHTSA = ROOT / "data" / "nhtsa_frontal_rigid_barrier_tests.csv"

B0, B1 = 2.5, 18.0  # true intercept [m/s] and slope [1/s]
MS, LS = 1500.0, 1.7  # standard test mass [kg] and width [m]


def _uniform_test(no, crush_depth, mass=MS, width=LS, noise=0.0, n=6):
    """A barrier test whose speed obeys the CRASH3 energy at (B0, B1), plus speed noise."""
    A, B, G = crush.coefficients_from_campbell(B0, B1, MS, LS)
    energy = float(crush.uniform_crush_energy(crush_depth, width, A, B, G))
    speed = math.sqrt(2 * energy / mass) + noise
    return BarrierTest(no, "MAKE", "MODEL", "2000", mass, speed, speed, width, (crush_depth,) * n)


def test_exact_recovery_with_test_weight_correction():
    """Tests of different masses and widths from one A, B: the energy-basis fit is exact."""
    tests = [
        _uniform_test(1, 0.25, mass=1350.0, width=1.65),
        _uniform_test(2, 0.45, mass=1600.0, width=1.75),
        _uniform_test(3, 0.60, mass=1500.0, width=1.70, n=4),
        _uniform_test(4, 0.15, mass=1450.0, width=1.70, n=2),
    ]
    fit = fit_crush_coefficients(tests)
    A, B, G = crush.coefficients_from_campbell(B0, B1, MS, LS)
    assert pytest.approx(float(A), rel=1e-9) == fit.A
    assert pytest.approx(float(B), rel=1e-9) == fit.B
    assert pytest.approx(float(G), rel=1e-9) == fit.G
    assert np.max(np.abs(fit.residuals)) < 1e-9
    # The uncorrected speeds do not lie on one line: the correction matters here.
    raw = np.array([t.speed for t in tests])
    x = np.array([t.depths[0] for t in tests])
    assert np.max(np.abs(raw - np.polyval(np.polyfit(x, raw, 1), x))) > 0.05


def test_gauss_newton_matches_closed_form_for_uniform_profiles():
    rng = np.random.default_rng(11)
    depths = rng.uniform(0.1, 0.7, 7)
    tests = [_uniform_test(i, d, noise=rng.normal(0, 0.4)) for i, d in enumerate(depths)]
    fit = fit_crush_coefficients(tests)
    slope, icept = np.polyfit(depths, [t.speed for t in tests], 1)
    assert fit.b0 == pytest.approx(icept, rel=1e-9)
    assert fit.b1 == pytest.approx(slope, rel=1e-9)
    assert fit.closed_form == pytest.approx((icept, slope), rel=1e-9)
    forced = fit_crush_coefficients(tests, intercept="forced", b0=B0)
    y = np.array([t.speed for t in tests]) - B0
    assert forced.b1 == pytest.approx(np.sum(depths * y) / np.sum(depths**2), rel=1e-9)
    assert forced.b0 == B0 and forced.stderr["b0_mps"] == 0.0


def test_irregular_profiles_fit_exactly_where_the_line_does_not():
    """Non-uniform profiles: the exact model recovers (b0, b1), a line on mean crush cannot."""
    A, B, G = crush.coefficients_from_campbell(B0, B1, MS, LS)
    profiles = [(0.1, 0.5, 0.6, 0.3), (0.4, 0.2), (0.2, 0.7, 0.8, 0.8, 0.6, 0.1), (0.05, 0.3)]
    tests = []
    for i, p in enumerate(profiles):
        energy = float(crush.crush_energy(jnp.array(p), LS, A, B, G))
        v = math.sqrt(2 * energy / MS)
        tests.append(BarrierTest(i, "M", "X", "1999", MS, v, v, LS, p))
    fit = fit_crush_coefficients(tests)
    assert fit.b0 == pytest.approx(B0, rel=1e-9) and fit.b1 == pytest.approx(B1, rel=1e-9)
    assert abs(fit.closed_form[1] - B1) > 1e-3 * B1


def _replicate(key, free, n=6, sigma=0.5):
    """One synthetic study: fixed crush levels, speeds with Gaussian noise; the estimates."""
    x = jnp.linspace(0.1, 0.6, n)
    y = B0 + B1 * x + sigma * jax.random.normal(key, (n,))
    theta, _, normal, rss, _ = crushfit.gauss_newton_line(x, jnp.zeros(n), y, jnp.ones(n), B0, free=free)
    cov = crushfit.line_covariance(normal, rss, n, free)
    return theta, jnp.sqrt(jnp.diag(cov))


@pytest.mark.parametrize("free", [True, False])
def test_standard_errors_are_honest(free):
    """Over 400 seeds the 95% t-interval holds the truth 95% of the time.

    With 400 replications the binomial standard error of a 95% coverage is sqrt(.95*.05/400) =
    0.011; the band 0.95 +- 0.04 is 3.7 standard errors, so a correct fit fails it about once in
    5000 runs, while a 20% error in the standard errors moves coverage by about 4 points.
    """
    reps, n = 400, 6
    keys = jax.random.split(jax.random.PRNGKey(2024 + free), reps)
    theta, se = jax.vmap(lambda k: _replicate(k, free, n))(keys)
    quantile = stats.t.ppf(0.975, n - (2 if free else 1))
    truth = np.array([B0, B1])
    inside = np.abs(np.asarray(theta) - truth) <= quantile * np.asarray(se)
    coverage_b1 = inside[:, 1].mean()
    assert abs(coverage_b1 - 0.95) < 0.04
    if free:
        assert abs(inside[:, 0].mean() - 0.95) < 0.04
    # The estimates are unbiased to within their Monte Carlo error.
    assert abs(float(np.mean(theta[:, 1])) - B1) < 4 * float(np.std(theta[:, 1])) / math.sqrt(reps)


def test_fit_recovers_truth_from_noisy_tests_within_its_interval():
    rng = np.random.default_rng(5)
    tests = [_uniform_test(i, d, noise=rng.normal(0, 0.3)) for i, d in enumerate(np.linspace(0.1, 0.7, 8))]
    fit = fit_crush_coefficients(tests)
    q = stats.t.ppf(0.999, fit.dof)
    assert abs(fit.b0 - B0) < q * fit.stderr["b0_mps"]
    assert abs(fit.b1 - B1) < q * fit.stderr["b1_per_s"]
    # A and B are strongly correlated; the reported covariance is consistent with the correlation.
    assert fit.cov_ab == pytest.approx(
        fit.corr_ab * fit.stderr["A_N_per_m"] * fit.stderr["B_N_per_m2"], rel=1e-9
    )


def test_weights_zero_drops_a_test():
    rng = np.random.default_rng(8)
    tests = [_uniform_test(i, d, noise=rng.normal(0, 0.3)) for i, d in enumerate([0.2, 0.3, 0.5, 0.6])]
    outlier = _uniform_test(9, 0.4, noise=6.0)
    weighted = fit_crush_coefficients([*tests, outlier], weights=[1, 1, 1, 1, 0])
    plain = fit_crush_coefficients(tests)
    assert weighted.b1 == pytest.approx(plain.b1, rel=1e-9)
    assert weighted.b0 == pytest.approx(plain.b0, rel=1e-9)
    with pytest.raises(CrushFitError, match="weights: 2 values for 5 tests"):
        fit_crush_coefficients([*tests, outlier], weights=[1, 1])


def test_restitution_scales_the_delta_v_line():
    tests = [_uniform_test(i, d) for i, d in enumerate([0.2, 0.5])]
    record = crushfit.fit_to_json(fit_crush_coefficients(tests, restitution=0.1))
    assert record["delta_v_line"]["b1_per_s"] == pytest.approx(1.1 * record["b1_per_s"])
    assert record["b1_per_s"] == pytest.approx(B1)  # the EES basis is unchanged
    with pytest.raises(CrushFitError, match=r"--restitution = 1.5"):
        fit_crush_coefficients(tests, restitution=1.5)


def test_single_test_free_refused_forced_warns():
    one = [_uniform_test(7, 0.4)]
    with pytest.raises(
        CrushFitError, match=r"--intercept free: 2000 MAKE MODEL has 1 usable test \(test 7\)"
    ):
        fit_crush_coefficients(one, intercept="free")
    fit = fit_crush_coefficients(one, intercept="forced")
    assert any("highly unreliable" in w for w in fit.warnings)
    assert fit.stderr["b1_per_s"] is None and fit.cov_ab is None
    assert fit.b0 == pytest.approx(5 * MPH)
    # b1 passes through the single point exactly.
    assert fit.b0 + fit.b1 * 0.4 == pytest.approx(one[0].speed, rel=1e-12)


def test_same_crush_refused_for_free_intercept():
    tests = [_uniform_test(1, 0.4, noise=0.1), _uniform_test(2, 0.4, noise=-0.1)]
    with pytest.raises(CrushFitError, match="all have the same crush"):
        fit_crush_coefficients(tests)


CSV = """# a comment line
# another
test_no,test_date,make,model,model_year,mass_kg,speed_kmh,vehicle_width_mm,damage_width_mm,c1_mm,c2_mm,c3_mm,c4_mm,c5_mm,c6_mm
10,2000-01-01,ACME,ROADSTER,2000,1500,48.0,1700,1700,500,520,0,0,0,0
11,2000-02-01,ACME,ROADSTER,2000,1520,40.0,1700,,400,420,430,410,0,0
12,2000-03-01,ACME,ROADSTER,2000,1500,56.0,1700,1700,-500,-520,-530,-510,-500,-490
13,2000-04-01,ACME,ROADSTER,2000,1500,56.0,1700,1700,500,520,530,0,0,0
14,2000-05-01,ACME,ROADSTER,2000,1500,56.0,,10000,1000,1000,1000,1000,1000,1000
15,2000-06-01,ACME,ROADSTER,2000,,56.0,1700,1700,500,500,500,500,500,500
20,2001-01-01,ACME,COUPE,1990,1200,16.0,1600,1600,50,60,60,50,0,0
21,2001-01-01,ACME,COUPE,1990,1200,32.0,1600,1600,250,260,260,250,0,0
22,2001-01-02,ACME,COUPE,1990,1200,32.0,1600,1600,400,410,410,400,0,0
24,2001-01-02,ACME,COUPE,1990,1200,48.0,1600,1600,700,710,710,700,0,0
"""


def test_reader_rejects_bad_rows_with_reasons(tmp_path):
    path = tmp_path / "tests.csv"
    path.write_text(CSV)
    data = nhtsa.read_barrier_tests(path)
    reasons = {r.test_no: r.reason for r in data.rejected}
    assert "c1_mm = -500: negative crush" in reasons[12]
    assert "3 crush points" in reasons[13] and "2, 4 or 6" in reasons[13]
    assert "damage_width_mm = 10000" in reasons[14]
    assert "mass_kg" in reasons[15]
    assert "test(s) 23" in reasons[24] and "cumulative" in reasons[24]
    kept = {t.test_no: t for t in data.tests}
    assert set(kept) == {10, 11, 20, 21, 22}
    assert kept[10].depths == pytest.approx((0.5, 0.52))  # trailing zeros: a 2-point profile
    assert len(kept[11].depths) == 4 and kept[11].damage_width == pytest.approx(1.7)
    assert any("vehicle width stands in" in n for n in kept[11].notes)
    # Repeated impacts: cumulative energy, root of the sum of squared speeds.
    assert data.series == [(20, 21, 22, 24)]
    kmh = KILOMETRE_PER_HOUR
    assert kept[22].energy_speed == pytest.approx(kmh * math.sqrt(16**2 + 32**2 + 32**2))
    assert kept[20].energy_speed == pytest.approx(16 * kmh)


def test_reader_missing_column_and_file(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("make,model\nA,B\n")
    with pytest.raises(BarrierTestError, match=r"missing column.*model_year"):
        nhtsa.read_barrier_tests(path)
    with pytest.raises(BarrierTestError, match="cannot be read"):
        nhtsa.read_barrier_tests(tmp_path / "absent.csv")


def test_nhtsa_export():
    """The NHTSA export as published: the README's bad rows and repeated impacts are found."""
    data = nhtsa.read_barrier_tests(NHTSA)
    reasons = {r.test_no: r.reason for r in data.rejected}
    for bad in (2037, 2329, 2380, 4417, 4418, 4419, *range(4671, 4688)):
        assert bad in reasons, bad
    assert "negative crush" in reasons[4417] and "4336" in reasons[2037]
    readme_series = [(1201, 1205), (1216, 1221), (1229, 1233), (1935, 1938), (1948, 1951),
                     (1952, 1955), (2175, 2179), (2180, 2184), (2349, 2353)]  # fmt: skip
    found = {(s[0], s[-1]) for s in data.series}
    assert set(readme_series) <= found
    # Every other series found has no usable crush at all, so nothing else is treated as cumulative.
    kept = {t.test_no for t in data.tests}
    for first, last in found - set(readme_series):
        assert not kept & set(range(first, last + 1))
    assert "2178" in reasons[2179]
    groups = nhtsa.group_tests(data.tests)
    accord = nhtsa.select_groups(groups, "honda accord 2001")
    assert list(accord) == ["2001 HONDA ACCORD"]
    assert [t.test_no for t in accord["2001 HONDA ACCORD"]] == [3787, 3807, 4319]
    fit = fit_crush_coefficients(accord["2001 HONDA ACCORD"], intercept="forced")
    assert 15.0 < fit.b1 < 45.0  # 0.85-2.5 mph/in, the range of published frontal slopes
    taurus = groups["1986 FORD TAURUS"]
    assert [t.test_no for t in taurus] == [1201, 1202, 1203, 1204, 1205]
    assert taurus[-1].energy_speed > taurus[-1].speed
