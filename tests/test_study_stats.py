"""Statistics of uncertainty studies against closed forms: distributions, designs, spread,
claim probabilities, Sobol' and Morris indices, inert keys.

Every expected number comes from a closed form (the Ishigami function's variance
decomposition, inverse CDFs in terms of ``scipy.special``, the Clopper-Pearson ends for 0
or n successes, Hyndman and Fan's type-7 quantile) or from a SciPy function that marc does
not call, never from marc's own output.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats

from marc.studies.distributions import (Choice, LogUniform, Normal, TruncatedNormal, Uniform,
                                        from_spec)
from marc.studies.sampling import draw, morris, noise_seeds, saltelli
from marc.studies.sensitivity import (MIN_BASE_SAMPLES, morris_indices, most_influential,
                                      sobol_indices, sobol_second_order)
from marc.studies.statistics import (check_probability, claim_probability, ecdf, inert_keys,
                                     summarize)

# Ishigami function, x_i uniform on [-pi, pi]: f = sin x1 + a sin^2 x2 + b x3^4 sin x1.
# Variances (Ishigami and Homma 1990; Sobol' and Levitan 1999): V1 = (1 + b pi^4 / 5)^2 / 2,
# V2 = a^2 / 8, V3 = 0, V13 = b^2 pi^8 (1/18 - 1/50), V = V1 + V2 + V13.
A, B = 7.0, 0.1
V1 = 0.5 * (1 + B * np.pi**4 / 5) ** 2
V2 = A**2 / 8
V13 = B**2 * np.pi**8 * (1 / 18 - 1 / 50)
V = V1 + V2 + V13
ISHIGAMI_S1 = np.array([V1, V2, 0.0]) / V
ISHIGAMI_ST = np.array([V1 + V13, V2, V13]) / V
ISHIGAMI_KEYS = {k: Uniform(-np.pi, np.pi) for k in ("x1", "x2", "x3")}


def ishigami(samples: pd.DataFrame) -> np.ndarray:
    x1, x2, x3 = (samples[k].to_numpy() for k in ISHIGAMI_KEYS)
    return np.sin(x1) + A * np.sin(x2) ** 2 + B * x3**4 * np.sin(x1)


def test_the_closed_forms_give_the_published_ishigami_indices():
    """The decomposition above against the indices quoted to four digits for a=7, b=0.1."""
    assert ISHIGAMI_S1 == pytest.approx([0.3139, 0.4424, 0.0], abs=1e-4)
    assert ISHIGAMI_ST == pytest.approx([0.5576, 0.4424, 0.2437], abs=1e-4)


def test_sobol_indices_of_the_ishigami_function():
    """N = 1024 base samples: each index within its own interval and within 0.05 of the
    closed form (the estimators' error shrinks as 1/sqrt(N); 0.05 leaves room)."""
    design = saltelli(ISHIGAMI_KEYS, 1024, seed=1)
    assert len(design.samples) == 1024 * (3 + 2)
    df = sobol_indices(design.problem, ishigami(design.samples), seed=2)
    assert df["parameter"].tolist() == ["x1", "x2", "x3"]
    for column, truth in (("S1", ISHIGAMI_S1), ("ST", ISHIGAMI_ST)):
        error = np.abs(df[column].to_numpy() - truth)
        assert (error <= df[f"{column}_conf"].to_numpy()).all(), (column, error)
        assert (error <= 0.05).all(), (column, error)
        assert (df[f"{column}_conf"] < 0.1).all()                # an informative interval


def test_second_order_sobol_indices_of_the_ishigami_function():
    """S13 = V13 / V and S12 = S23 = 0, each within its interval at N = 1024."""
    design = saltelli(ISHIGAMI_KEYS, 1024, seed=3, second_order=True)
    assert len(design.samples) == 1024 * (2 * 3 + 2)
    y = ishigami(design.samples)
    df = sobol_second_order(design.problem, y, seed=4)
    assert list(zip(df["parameter_1"], df["parameter_2"])) == [("x1", "x2"), ("x1", "x3"),
                                                               ("x2", "x3")]
    error = np.abs(df["S2"].to_numpy() - [0.0, V13 / V, 0.0])
    assert (error <= df["S2_conf"].to_numpy()).all(), error
    first = sobol_indices(design.problem, y, second_order=True, seed=4)
    assert np.abs(first["ST"].to_numpy() - ISHIGAMI_ST).max() <= 0.05


def test_sobol_indices_of_a_choice_are_those_of_the_discrete_variable():
    """f = c + x, c one of {0, 1} with weights 9:1 and x uniform on [0, 1]: additive, so
    S1 = ST = Var(c) / (Var(c) + Var(x)), Var(c) = p (1 - p) with p = 1/10, Var(x) = 1/12."""
    design = saltelli({"c": Choice([0, 1], weights=[9, 1]), "x": Uniform(0, 1)}, 1024, seed=5)
    y = design.samples["c"].to_numpy() + design.samples["x"].to_numpy()
    df = sobol_indices(design.problem, y, seed=6)
    var_c, var_x = 0.1 * 0.9, 1 / 12
    share = np.array([var_c, var_x]) / (var_c + var_x)
    for column in ("S1", "ST"):
        assert df[column].to_numpy() == pytest.approx(share, abs=0.05)


def test_too_few_base_samples_for_sobol_indices_are_refused():
    small = saltelli(ISHIGAMI_KEYS, MIN_BASE_SAMPLES // 2, seed=0)
    with pytest.raises(ValueError, match=r"^Y: .*fewer than SALib needs for the indices "
                                         rf"asked; expected N >= {MIN_BASE_SAMPLES}"):
        sobol_indices(small.problem, ishigami(small.samples))
    enough = saltelli(ISHIGAMI_KEYS, MIN_BASE_SAMPLES, seed=0)
    assert len(sobol_indices(enough.problem, ishigami(enough.samples))) == 3


@pytest.mark.parametrize("change, message", [
    (lambda y: y[:-1], r"^Y: 319 rows are not N \* 5 with N a power of two"),
    (lambda y: y[:-5], r"^Y: 315 rows are not N \* 5 with N a power of two"),
    (lambda y: np.where(np.arange(y.size) == 7, np.nan, y), r"^Y: 1 of .* NaN"),
    (lambda y: np.ones_like(y), r"^Y: every row is 1.0"),
    (lambda y: y.reshape(-1, 5), r"^Y: shape \(64, 5\) is not one-dimensional"),
])
def test_sobol_indices_refuse_outputs_that_do_not_fit(change, message):
    design = saltelli(ISHIGAMI_KEYS, 64, seed=0)
    with pytest.raises(ValueError, match=message):
        sobol_indices(design.problem, change(ishigami(design.samples)))


@pytest.mark.parametrize("options, message", [
    ({"conf_level": 1.0}, r"^conf_level: 1.0 is not in \(0, 1\)"),
    ({"num_resamples": 1}, r"^num_resamples: 1 is not an integer >= 2"),
    ({"second_order": True},
     r"^Y: 320 rows are not N \* 8 with N a power of two for 3 keys with second"),
])
def test_sobol_indices_refuse_bad_options(options, message):
    design = saltelli(ISHIGAMI_KEYS, 64, seed=0)
    with pytest.raises(ValueError, match=message):
        sobol_indices(design.problem, ishigami(design.samples), **options)


def test_quantiles_of_a_normal_from_a_sobol_draw():
    """2**16 scrambled Sobol' points of Normal(0, 1): the 5, 50 and 95 % quantiles within
    1e-3 of scipy.stats.norm.ppf (plain random points of this size have a standard error
    of sqrt(p (1 - p) / n) / phi(z) = 8e-3 at the 5 % quantile)."""
    x = draw({"x": Normal(0.0, 1.0)}, 2**16, "sobol", seed=11)["x"].to_numpy()
    s = summarize(np.r_[x, [np.nan] * 3])
    assert (s.n_ok, s.n_failed) == (2**16, 3)
    assert [s.q05, s.median, s.q95] == pytest.approx(stats.norm.ppf([0.05, 0.5, 0.95]),
                                                     abs=1e-3)


def test_summarize_uses_type_7_quantiles_and_counts_failures():
    """0, 1, ..., 10: type 7 interpolates at position (n - 1) q, so the q-quantile is 10 q
    (types 4 to 6 and 8, 9 put the 5 % quantile elsewhere)."""
    s = summarize(np.r_[np.arange(11.0)[::-1], np.nan])
    assert s == pytest.approx((5.0, 0.5, 9.5, 11, 1))
    assert summarize([np.nan, None])[3:] == (0, 2)
    assert all(math.isnan(v) for v in summarize([np.nan])[:3])
    with pytest.raises(ValueError, match=r"^values: 1 infinite"):
        summarize([1.0, np.inf])


U = np.array([0.0, 1e-6, 0.01, 0.2, 0.5, 0.77, 0.99, 1 - 1e-9])


@pytest.mark.parametrize("dist, closed_form", [
    (Uniform(-2.0, 3.0), lambda u: -2.0 + 5.0 * u),
    (LogUniform(1e-3, 10.0), lambda u: 1e-3 * (10.0 / 1e-3) ** u),
    (Normal(1.5, 0.2), lambda u: 1.5 + 0.2 * np.sqrt(2) * special.erfinv(2 * u - 1)),
    # Phi^-1(Phi(alpha) + u (Phi(beta) - Phi(alpha))), alpha, beta the ends in std units
    (TruncatedNormal(1.0, 0.5, 0.2, 2.5),
     lambda u: 1.0 + 0.5 * special.ndtri(special.ndtr(-1.6)
                                         + u * (special.ndtr(3.0) - special.ndtr(-1.6)))),
])
def test_ppf_is_the_inverse_cdf(dist, closed_form):
    assert dist.ppf(U) == pytest.approx(closed_form(U), rel=1e-9, abs=1e-12)
    assert dist.ppf(U.reshape(2, 4)).shape == (2, 4)


@pytest.mark.parametrize("dist, support", [
    (Uniform(-2.0, 3.0), (-2.0, 3.0)), (LogUniform(1e-3, 10.0), (1e-3, 10.0)),
    (Normal(1.5, 0.2), (-math.inf, math.inf)),
    (TruncatedNormal(1.0, 0.5, 0.2, 2.5), (0.2, 2.5)),
])
def test_values_lie_in_the_support(dist, support):
    assert dist.support == support
    x = dist.ppf(np.linspace(0.0, 1.0, 101)[1:-1])
    assert ((support[0] <= x) & (x <= support[1])).all()


@pytest.mark.parametrize("dist", [Uniform(0, 1), LogUniform(1, 2), Normal(0, 1),
                                  TruncatedNormal(0, 1, -1, 1), Choice([1, 2])])
def test_ppf_refuses_samples_outside_the_unit_interval(dist):
    with pytest.raises(ValueError, match=r"^u: 1.5 is outside \[0, 1\]"):
        dist.ppf([0.5, 1.5])


def test_ppf_of_a_choice_matches_scipy_rv_discrete():
    """scipy's rv_discrete ppf gives the index whose CDF first reaches u; away from the
    jumps (measure zero) that is the value taken."""
    values, weights = [10, 20, 30, 40], [1.0, 0.0, 2.0, 1.0]
    u = np.random.default_rng(0).random(1000)
    index = stats.rv_discrete(values=(range(4), np.array(weights) / 4)).ppf(u).astype(int)
    dist = Choice(values, weights)
    assert (dist.ppf(u) == np.array(values)[index]).all()
    assert dist.support == (10, 30, 40)
    shares = pd.Series(dist.ppf((np.arange(4000) + 0.5) / 4000)).value_counts(normalize=True)
    assert shares.to_dict() == {30: 0.5, 10: 0.25, 40: 0.25}
    assert Choice(["a", "b"]).ppf([0.1, 0.6]).tolist() == ["a", "b"]


@pytest.mark.parametrize("make, message", [
    (lambda: Normal(0.0, -0.1), r"^std: -0.1 is not positive; expected a standard deviation"),
    (lambda: Normal(0.0, 0.0), r"^std: 0.0 is not positive"),
    (lambda: Uniform(2.0, 1.0), r"^high: 1.0 is not above low \(2.0\); expected low < high$"),
    (lambda: Uniform(1.0, 1.0), r"^high: 1.0 is not above low"),
    (lambda: LogUniform(0.0, 1.0), r"^low: 0.0 is not positive; expected 0 < low < high$"),
    (lambda: TruncatedNormal(0.0, 1.0, 1.0, 1.0), r"^high: 1.0 is not above low"),
    (lambda: TruncatedNormal(0.0, -1.0, 0.0, 1.0), r"^std: -1.0 is not positive"),
    (lambda: Uniform(0.0, math.inf), r"^high: inf is not finite"),
    (lambda: Uniform(True, 2.0), r"^low: True is not a number"),
    (lambda: Choice([]), r"^values: \[\] is not a non-empty list"),
    (lambda: Choice([1, "a"]), r"^values: .* mixes kinds"),
    (lambda: Choice([1, 2], [1.0, -1.0]), r"^weights: .* negative weight \(-1.0\)"),
    (lambda: Choice([1, 2], [0, 0]), r"^weights: \[0, 0\] sums to 0"),
    (lambda: Choice([1, 2], [1.0]), r"^weights: \[1.0\] has 1 weights for 2 values"),
])
def test_invalid_fields_are_refused_by_name(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("spec, dist", [
    ({"uniform": [0.5, 2]}, Uniform(0.5, 2.0)),
    ({"log_uniform": [1e-4, 1e-2]}, LogUniform(1e-4, 1e-2)),
    ({"normal": [1, 0.1]}, Normal(1.0, 0.1)),
    ({"truncated_normal": [1, 0.1, 0.8, 1.2]}, TruncatedNormal(1.0, 0.1, 0.8, 1.2)),
    ({"choice": [0.5, 1.0]}, Choice((0.5, 1.0))),
    ({"dist": "normal", "mean": 1, "std": 0.1}, Normal(1.0, 0.1)),
    ({"dist": "choice", "values": ["a", "b"], "weights": [1, 3]}, Choice(("a", "b"), (1, 3))),
])
def test_from_spec_reads_the_short_and_the_long_form(spec, dist):
    assert from_spec(spec, "vary.plant.J") == dist


@pytest.mark.parametrize("spec, message", [
    ({"uniform": [2, 0.5]}, r"^vary\.plant\.J\.high: 0.5 is not above low \(2.0\)"),
    ({"dist": "normal", "mean": 1, "std": -0.1}, r"^vary\.plant\.J\.std: -0.1 is not positive"),
    ({"dist": "normal", "mean": 1}, r"^vary\.plant\.J\.std: missing"),
    ({"dist": "normal", "mean": 1, "std": 1, "sd": 1}, r"^vary\.plant\.J\.sd: 1 is not a field"),
    ({"dist": "gauss"}, r"^vary\.plant\.J\.dist: 'gauss' is not a distribution; expected one"),
    ({"gauss": [1, 2]}, r"^vary\.plant\.J: 'gauss' is not a distribution"),
    ({"uniform": [1]}, r"^vary\.plant\.J\.uniform: \[1\] is not a list of 2 numbers; "
                       r"expected \[low, high\]$"),
    ({"uniform": [0, 1], "normal": [0, 1]}, r"^vary\.plant\.J: .* has 2 keys and no 'dist'"),
    ([0, 1], r"^vary\.plant\.J: \[0, 1\] is not a mapping"),
    ({"normal": [1, "0.1"]}, r"^vary\.plant\.J\.std: '0.1' is not a number"),
])
def test_from_spec_errors_name_the_path(spec, message):
    with pytest.raises(ValueError, match=message):
        from_spec(spec, "vary.plant.J")


@pytest.mark.parametrize("p", [1.5, -0.1, math.nan, True, "0.9"])
def test_a_probability_outside_0_1_is_refused(p):
    with pytest.raises(ValueError, match=r"^claims\.settles\.probability: .* is not in "
                                         r"\[0, 1\]; expected a probability$"):
        check_probability(p, "claims.settles.probability")


def test_a_probability_in_0_1_is_accepted():
    assert [check_probability(p, "p") for p in (0, 0.95, 1)] == [0.0, 0.95, 1.0]


def test_claim_probability_counts_failures_and_gives_the_clopper_pearson_interval():
    """For k of n, the ends are Beta quantiles (alpha = 0.05): low = B(alpha/2; k, n-k+1),
    high = B(1-alpha/2; k+1, n-k); with k = n, low = (alpha/2)^(1/n), and with k = 0,
    high = 1 - (alpha/2)^(1/n)."""
    all_ok = claim_probability([True] * 20)
    assert all_ok == pytest.approx((1.0, 0.025 ** (1 / 20), 1.0, 20, 20))
    none_ok = claim_probability(np.zeros(20, dtype=bool))
    assert none_ok == pytest.approx((0.0, 0.0, 1 - 0.025 ** (1 / 20), 0, 20))
    mixed = claim_probability([True] * 7 + [False] + [None, np.nan])   # 2 failed rows
    assert mixed[3:] == (7, 10)
    assert mixed[:3] == pytest.approx((0.7, stats.beta.ppf(0.025, 7, 4),
                                       stats.beta.ppf(0.975, 8, 3)))
    nullable = claim_probability(pd.Series([True, pd.NA, False], dtype="boolean"))
    assert nullable[3:] == (1, 3)
    with pytest.raises(ValueError, match=r"^ok: 'yes' \(row 1\) is not a bool"):
        claim_probability([True, "yes"])


@pytest.mark.parametrize("method", ["sobol", "lhs", "random"])
def test_draws_are_reproducible_by_seed(method):
    dists = {"plant.J": LogUniform(1e-3, 1e-2), "plant.coulomb": Normal(0.02, 0.002),
             "trajectory.kind": Choice(["s_curve", "sine"])}
    first = draw(dists, 32, method, seed=7)
    assert first.columns.tolist() == ["sample", *dists]
    assert first["sample"].tolist() == list(range(32))
    pd.testing.assert_frame_equal(first, draw(dists, 32, method, seed=7))
    assert not first["plant.J"].equals(draw(dists, 32, method, seed=8)["plant.J"])


def test_designs_and_noise_seeds_are_reproducible_by_seed():
    dists = {"a": Uniform(0, 1), "b": Normal(0, 1)}
    for make in (lambda s: saltelli(dists, 16, s), lambda s: morris(dists, 4, 4, s)):
        pd.testing.assert_frame_equal(make(3).samples, make(3).samples)
        assert not make(3).samples.equals(make(4).samples)
    seeds = noise_seeds(3, 1000)
    assert seeds.dtype == np.int64 and (seeds >= 0).all() and len(set(seeds)) == 1000
    assert (seeds == noise_seeds(3, 1000)).all()
    assert (noise_seeds(3, 10) == seeds[:10]).all()            # a sample's seed keeps
    assert not set(noise_seeds(4, 1000)) & set(seeds)           # another study's seeds


def test_a_latin_hypercube_puts_one_point_in_each_stratum():
    samples = draw({"a": Uniform(0, 1), "b": Uniform(0, 1)}, 50, "lhs", seed=0)
    for key in ("a", "b"):
        assert sorted(np.floor(samples[key] * 50).astype(int)) == list(range(50))


@pytest.mark.parametrize("make, message", [
    (lambda: draw({"a": Uniform(0, 1)}, 100, "sobol", 0),
     r"^n: 100 is not a power of two; expected a power of two .* \(nearest: 64 or 128\)$"),
    (lambda: saltelli({"a": Uniform(0, 1)}, 1000, 0), r"^n_base: 1000 is not a power of two"
                                                      r".*\(nearest: 512 or 1024\)$"),
    (lambda: draw({"a": Uniform(0, 1)}, 8, "grid", 0), r"^method: 'grid' is not a sampling"),
    (lambda: draw({"a": Uniform(0, 1)}, 0, "lhs", 0), r"^n: 0 is not an integer >= 1"),
    (lambda: draw({"a": 1.0}, 8, "lhs", 0), r"^dists\.a: 1.0 is not a distribution"),
    (lambda: draw({"sample": Uniform(0, 1)}, 8, "lhs", 0), r"^dists: key 'sample'"),
    (lambda: morris({"a": Uniform(0, 1)}, 4, 5, 0), r"^levels: 5 is odd"),
    (lambda: morris({"a": Uniform(0, 1)}, 1, 4, 0), r"^trajectories: 1 is not an integer >= 2"),
])
def test_bad_design_arguments_are_refused(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_morris_measures_of_a_linear_metric():
    """f = 3 a - b + 0 c with each key uniform on [0, 2]: every elementary effect of a key
    is c_i (high - low) (p - 1) / p, so mu_star = |c_i| * 2 * 3/4 and sigma = 0."""
    dists = {k: Uniform(0.0, 2.0) for k in "abc"}
    design = morris(dists, trajectories=10, levels=4, seed=1)
    assert len(design.samples) == 10 * (3 + 1)
    s = design.samples
    df = morris_indices(design.problem, design.unit, 3 * s["a"] - s["b"] + 0 * s["c"],
                        levels=4)
    assert df["mu_star"].to_numpy() == pytest.approx([4.5, 1.5, 0.0])
    assert df["mu"].to_numpy() == pytest.approx([4.5, -1.5, 0.0])
    assert df["sigma"].to_numpy() == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert most_influential(df, 2) == ["a", "b"]
    with pytest.raises(ValueError, match=r"^X: .*expected the design's unit points"):
        morris_indices(design.problem, s[list(dists)].to_numpy() * 2, s["a"], levels=4)


def test_most_influential_ranks_sobol_tables_by_total_order():
    df = pd.DataFrame({"parameter": ["x", "y", "z"], "S1": [0.5, 0.1, 0.3],
                       "ST": [0.5, 0.2, 0.6]})
    assert most_influential(df, 2) == ["z", "x"]
    assert most_influential(df, 5) == ["z", "x", "y"]


def test_inert_keys_finds_the_key_that_does_not_enter():
    """x3 enters neither metric; x2 enters one only, weakly; the table is long (a row per
    sample and controller), as a study writes it."""
    design = saltelli({k: Uniform(1.0, 2.0) for k in ("x1", "x2", "x3")}, 16, seed=0)
    s = design.samples
    rows = [pd.DataFrame({"sample": s["sample"], "controller": name,
                          "error": gain * s["x1"], "effort": s["x1"] ** 2 + 1e-3 * s["x2"]})
            for name, gain in (("PID", 1.0), ("I-adaptive", 0.5))]
    metrics = pd.concat(rows, ignore_index=True)
    assert inert_keys(s, metrics) == ["x3"]
    metrics.loc[metrics["sample"] == 3, "error"] = np.nan          # a failed row
    assert inert_keys(s, metrics) == ["x3"]
    assert inert_keys(s, metrics.drop(columns="effort")) == ["x2", "x3"]


def test_inert_keys_needs_a_one_at_a_time_design():
    samples = draw({"a": Uniform(0, 1), "b": Uniform(0, 1)}, 16, "sobol", seed=0)
    metrics = pd.DataFrame({"sample": samples["sample"], "error": samples["a"]})
    with pytest.raises(ValueError, match=r"^samples: no two rows differ in 'a' alone"):
        inert_keys(samples, metrics)


def test_ecdf_steps_over_the_rows_that_did_not_fail():
    x, p = ecdf([3.0, np.nan, 1.0, 2.0, 2.0])
    assert x.tolist() == [1.0, 2.0, 2.0, 3.0]
    assert p.tolist() == [0.25, 0.5, 0.75, 1.0]


def test_a_name_with_a_bar_stays_one_markdown_cell():
    """A controller named 'P|D' (a valid name) in a study report's or the budget's table."""
    from marc.studies.budget import format_budget
    from marc.studies.markdown import cell
    assert cell("P|D\nx") == "P\\|D x"
    row = {"rmsd": 0.01, "reversal_peak": 0.02}
    table = format_budget({"controllers": ["P|D"], "cases": {"none": {"P|D": row}},
                           "shares": {"none": {}}})
    header = table.splitlines()[0]
    assert header.replace("\\|", "").count("|") == 1 + 4 + 1, header
    from marc.studies.markdown import code
    assert code("controllers.P|D.pole") == "`controllers.P\\|D.pole`"   # a key as a cell


def test_a_controller_name_with_a_space_can_be_claimed():
    """Every name a scenario accepts can be named in expect (before: 'P D' was refused)."""
    from marc.config import from_dict
    sc = from_dict({"name": "x", "duration": 0.1, "plant": {"kind": "ideal"},
                    "controllers": [{"name": "PID", "kind": "pid"},
                                    {"name": "P D", "kind": "pid"}],
                    "expect": [{"metric": "P D.rmsd / PID.rmsd", "max": 1.01}]})
    assert sc.expect[0].metric == "P D.rmsd / PID.rmsd"
