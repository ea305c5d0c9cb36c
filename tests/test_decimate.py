"""Min/max (M4) decimation of long series for figures: bounded points, exact extremes."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run
from marc.plots.decimate import MinMaxDecimator, decimate


def _series(n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 4e-4                                   # ticks of Tu = 0.4 ms
    y = np.cumsum(rng.standard_normal(n)) * 1e-4
    y[rng.integers(0, n, 5)] += rng.choice([-1.0, 1.0], 5)    # a few single-tick spikes
    return t, y


@pytest.mark.slow
@pytest.mark.parametrize("n, buckets", [(10, 3), (2_000, 50), (150_000, 200), (1_500_000, 2000)])
def test_points_are_bounded_and_extremes_exact(n, buckets):
    t, y = _series(n)
    td, yd = decimate(t, y, buckets)
    assert len(td) <= 4 * buckets and np.all(np.diff(td) > 0)
    assert yd.max() == y.max() and yd.min() == y.min()          # exactly, the spikes too
    assert td[np.argmax(yd)] == t[np.argmax(y)] and td[np.argmin(yd)] == t[np.argmin(y)]
    idx = np.searchsorted(t, td)
    assert np.array_equal(t[idx], td) and np.array_equal(y[idx], yd)   # samples, not made up
    assert td[0] == t[0] and td[-1] == t[-1]


def test_every_bucket_keeps_its_min_max_first_and_last():
    t, y = _series(300_000)
    d = MinMaxDecimator(buckets=500)
    rng = np.random.default_rng(5)
    i = 0
    while i < len(t):                                          # chunks of random sizes
        k = int(rng.integers(1, 3000))
        d.add(t[i:i + k], y[i:i + k])
        i += k
    td, yd = d.result()
    assert np.array_equal(td, decimate(t, y, 500)[0])          # streamed = all at once
    key = np.floor(t / d.resolution).astype(np.int64) >> d.level
    kd = np.floor(td / d.resolution).astype(np.int64) >> d.level
    assert len(np.unique(key)) <= 500
    for k in np.unique(key):
        whole, kept = y[key == k], yd[kd == k]
        assert kept.max() == whole.max() and kept.min() == whole.min()
        assert kept[0] == whole[0] and kept[-1] == whole[-1]


def test_a_short_series_is_kept_whole():
    t, y = _series(1_000)
    td, yd = decimate(t, y, 2000)
    assert np.array_equal(td, t) and np.array_equal(yd, y)


def test_non_finite_values_are_dropped():
    td, yd = decimate(np.arange(5.0), np.array([0.0, np.nan, 2.0, np.inf, 1.0]), 100,
                      resolution=0.5)
    assert np.array_equal(td, [0.0, 2.0, 4.0]) and np.array_equal(yd, [0.0, 2.0, 1.0])


def test_bad_parameters():
    with pytest.raises(ValueError):
        MinMaxDecimator(buckets=0)
    with pytest.raises(ValueError):
        MinMaxDecimator(resolution=0.0)


def test_the_figures_read_decimated_series_with_exact_extremes(tmp_path):
    """read_series (what plot_run draws) on a 2 s run with 25 buckets: at most 100 points a
    series, and the largest |error| is the summary's max_abs_error, exactly (as logged: to
    21 significant bits)."""
    from conftest import make_scenario
    from marc.plots import read_series
    from marc.results.log_format import rounded as _rounded
    summary = run(make_scenario(duration=2.0, controllers=[{"name": "PID"},
                                                           {"name": "Ia", "kind": "marc",
                                                            "adaptive": True}]), tmp_path)
    read = read_series(tmp_path / "run.mcap", summary, buckets=25)
    series = read.signals
    drawn = {"error", "theta", "u", "u_ff", "u_fb", "coupling_torque",
             "disturbance"}                                              # and no more
    assert set(series["PID"]) == drawn - {"u_ff"}                # PID reports none
    assert set(series["Ia"]) == drawn | {"J", "D", "U", "kappa", "held", "updated"}
    assert set(read.reference) == {"theta_d", "omega_d", "alpha_d"}
    for t, y in [*read.reference.values(), *series["PID"].values(), *series["Ia"].values()]:
        assert 2 <= len(t) <= 100
    for name in ("PID", "Ia"):
        t, e = series[name]["error"]
        logged = _rounded(np.array([summary.controllers[name].max_abs_error]))[0]
        assert np.max(np.abs(e)) == logged                 # as the log rounds it
        assert t[0] == 0.0 and t[-1] == pytest.approx(2.0 - 4e-4, abs=1e-12)
