"""Torque disturbances of marc.sim.disturbances against closed forms and scipy.

Oracles: closed forms; for the noise, its defining statistics (RMS, a Welch power spectrum
from scipy.signal confined to the band) and the independence of a value from the times
asked for with it.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy import signal

from marc.sim.disturbances import NoiseTorque, SineTorque, StepTorque, TabulatedTorque

TU = 1e-3


def test_step_torque_applies_from_its_time_on():
    d = StepTorque(amplitude=-2.5, time=0.3).torque(np.array([-1.0, 0.3 - 1e-12, 0.3, 7.0]))
    assert d.tolist() == [0.0, 0.0, -2.5, -2.5]


def test_sine_torque_takes_its_exact_values_at_the_quarter_periods():
    d = SineTorque(amplitude=1.5, frequency_hz=4.0).torque(
        np.array([0.0, 0.0625, 0.125, 0.1875, -0.0625, 1000.0625]))
    assert d == pytest.approx([0, 1.5, 0, -1.5, -1.5, 1.5], abs=1e-12)
    assert SineTorque(1.5, 4.0, math.pi / 2).torque(np.zeros(1)) == pytest.approx(1.5)


def _record(noise: NoiseTorque, seconds: float) -> np.ndarray:
    return noise.torque(noise.Tu * np.arange(round(seconds / noise.Tu)))


BANDS = [(20.0, 200.0), (0.0, 50.0)]


@pytest.mark.parametrize("band", BANDS)
def test_noise_filter_stops_everything_outside_its_band(band):
    noise = NoiseTorque(rms=0.8, band_hz=band, seed=0, Tu=TU)
    f, H = signal.freqz(noise.taps, worN=np.linspace(0.0, 0.5 / TU, 20001), fs=1 / TU)
    power = np.abs(H) ** 2
    outside = (f < band[0]) | (f > band[1])
    assert np.max(power[outside]) < 1e-6 * np.max(power)           # 60 dB
    assert np.sum(noise.taps**2) == pytest.approx(1.0, rel=1e-12)   # variance rms^2


@pytest.mark.parametrize("band, seed", list(zip(BANDS, [0, 11])))
def test_noise_has_its_rms_and_its_power_in_its_band(band, seed):
    noise = NoiseTorque(rms=0.8, band_hz=band, seed=seed, Tu=TU)
    d = _record(noise, 200.0)
    # about 2 (f_hi - f_lo) 200 s >= 2e4 independent samples: the RMS estimate's relative
    # standard deviation is below 1/sqrt(2 * 2e4) = 0.5 %; 3 % is six of them
    assert np.sqrt(np.mean(d**2)) == pytest.approx(0.8, rel=0.03)
    assert abs(np.mean(d)) < 0.03 * 0.8
    f, psd = signal.welch(d, fs=1 / TU, nperseg=4096)
    df = f[1] - f[0]
    total = np.sum(psd)
    # the filter's stopband is 60 dB down; Hann leakage is below that 4 bins off
    outside = (f < band[0] - 4 * df) | (f > band[1] + 4 * df)
    assert np.sum(psd[outside]) < 1e-4 * total
    # the shape: in each eighth of the band, the power of the filter's spectrum
    # 2 Tu rms^2 |H|^2 (one-sided); ~1e2 Welch segments and >= 25 bins an eighth give a
    # relative standard deviation near 3 %: 15 % is five of them
    expected = 2 * TU * 0.8**2 * np.abs(signal.freqz(noise.taps, worN=f, fs=1 / TU)[1]) ** 2
    edges = np.linspace(band[0], band[1], 9)
    for lo, hi in zip(edges[:-1], edges[1:]):
        part = (f >= lo) & (f < hi)
        assert np.sum(psd[part]) == pytest.approx(np.sum(expected[part]), rel=0.15)


def test_noise_is_its_fir_filter_over_the_seeded_white_noise():
    # the construction the docstring states, rebuilt with scipy.signal.lfilter over blocks
    # -2 .. 2 of white noise: d_k = rms sum_j h_j n_(k-j)
    noise = NoiseTorque(0.5, (10.0, 100.0), 9, TU)
    B = 4096
    white = np.concatenate([np.random.default_rng([9, b + 2**63]).standard_normal(B)
                            for b in range(-2, 3)])
    d = 0.5 * signal.lfilter(noise.taps, 1.0, white)
    k = np.arange(-2 * B, 3 * B)
    keep = k >= -B                                   # each filter's history is in the record
    assert noise.taps.size <= B
    assert noise.torque(TU * k[keep]) == pytest.approx(d[keep], abs=1e-12)


def test_noise_is_reproducible_for_a_seed():
    t = TU * np.arange(-5000, 20000)
    a, b, c = (NoiseTorque(0.5, (10.0, 100.0), seed, TU).torque(t) for seed in (3, 3, 4))
    assert np.array_equal(a, b)
    assert abs(np.corrcoef(a, c)[0, 1]) < 0.05


def test_noise_at_a_time_is_the_same_whatever_chunk_asks_for_it():
    # blocks -3 .. 3 of 4096 samples, more than the 4 blocks kept: kept and recomputed
    # blocks both serve the chunks; ``whole`` comes from an instance of its own
    whole_noise, noise = (NoiseTorque(0.5, (10.0, 100.0), 5, TU) for _ in range(2))
    rng = np.random.default_rng(0)
    t = np.concatenate((TU * np.arange(-3000, 12000), rng.uniform(-9.0, 13.0, 500)))
    whole = whole_noise.torque(t)
    cuts = np.sort(rng.choice(np.arange(1, t.size), 40, replace=False))
    chunks = np.concatenate([noise.torque(part) for part in np.split(t, cuts)])
    assert np.array_equal(chunks, whole)
    assert np.array_equal(noise.torque(t[::-1]), whole[::-1])
    one = rng.choice(t.size, 30, replace=False)
    assert np.array_equal([noise.torque(t[i:i + 1])[0] for i in one], whole[one])
    assert np.array_equal(noise.torque(t.reshape(-1, 100)), whole.reshape(-1, 100))


def test_noise_is_linear_between_its_samples():
    noise = NoiseTorque(0.5, (10.0, 100.0), 5, TU)
    k = np.arange(-50, 50)
    d = noise.torque(TU * k)
    between = noise.torque(TU * (k[:-1] + 0.25))
    assert between == pytest.approx(0.75 * d[:-1] + 0.25 * d[1:], abs=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"band_hz": (10.0, 500.0)}, r"^band_hz: \(10.0, 500.0\) Hz must satisfy 0 <= f_lo < "
                                 r"f_hi < 1/\(2 Tu\) = 500.0 Hz$"),
    ({"band_hz": (50.0, 20.0)}, r"^band_hz: \(50.0, 20.0\) Hz must satisfy"),
    ({"band_hz": (-1.0, 20.0)}, r"^band_hz: \(-1.0, 20.0\) Hz must satisfy"),
    ({"band_hz": (0.05, 20.0)}, r"^band_hz: \(0.05, 20.0\) Hz needs a filter of \d+ taps"),
    ({"band_hz": 20.0}, r"^band_hz: 20.0 must be two frequencies \(f_lo, f_hi\) \[Hz\]$"),
    ({"rms": 0.0}, r"^rms: 0.0 N m must be positive$"),
    ({"Tu": -1e-3}, r"^Tu: -0.001 s must be positive$"),
    ({"band_hz": ("low", 100.0)}, r"^band_hz: \('low', 100.0\) must be two frequencies"),
    ({"seed": 1.5}, r"^seed: 1.5 must be an integer >= 0$"),
    ({"seed": -1}, r"^seed: -1 must be an integer >= 0$"),
])
def test_noise_refuses_bad_arguments_naming_them(kwargs, message):
    args = {"rms": 1.0, "band_hz": (10.0, 100.0), "seed": 0, "Tu": TU, **kwargs}
    with pytest.raises(ValueError, match=message):
        NoiseTorque(**args)


def test_noise_refuses_a_time_that_is_not_finite():
    noise = NoiseTorque(1.0, (10.0, 100.0), 0, TU)
    for bad in (math.nan, math.inf, 1e16):
        with pytest.raises(ValueError, match=r"^t: every time must be finite and within "
                                             r"2\^62 Tu = 4611686018427388.0 s of 0 \[s\]$"):
            noise.torque(np.array([0.0, bad]))


def test_csv_torque_is_linear_between_samples_and_holds_its_ends(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("t_ms,torque[N m]\n0,1.0\n100,3.0\n300,-1.0\n")
    dist = TabulatedTorque.from_csv(path)
    d = dist.torque(np.array([-1.0, 0.0, 0.05, 0.2, 0.3, 5.0]))
    assert d == pytest.approx([1.0, 1.0, 2.0, 1.0, -1.0, -1.0], abs=1e-15)


@pytest.mark.parametrize("text, message", [
    ("t,torque\n0,1\n0,2\n", r"line 3, column t: 0.0 s is not after the previous row's 0.0 s"),
    ("t,torque\n0,1\n", r": 1 rows, expected at least 2$"),
    ("t\n0\n1\n", r": no column torque in the header"),
    ("t,torque[kN m]\n0,1\n1,2\n", r": column 'torque\[kN m\]': unit 'kN m' is not understood "
                                   r"\(expected N m\)$"),
    ("t,torque\n0,1\n1,inf\n", r"line 3, column torque: inf is not finite"),
])
def test_csv_torque_refuses_a_bad_table_naming_the_place(tmp_path, text, message):
    path = tmp_path / "d.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        TabulatedTorque.from_csv(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_csv_torque_refuses_a_fifo(tmp_path):
    fifo = tmp_path / "d.csv"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match=r"d.csv: a FIFO, not a regular file"):
        TabulatedTorque.from_csv(fifo)
