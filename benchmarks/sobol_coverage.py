"""Coverage of SALib's bootstrap intervals for Sobol' indices, against the base sample count.

``python benchmarks/sobol_coverage.py [--repeat R] [--level L]`` draws Saltelli's design
(:func:`marc.studies.sampling.saltelli`) for the Ishigami function (a = 7, b = 0.1, keys
uniform on [-pi, pi]) with R seeds at each base sample count N, and prints, for S1 and ST,
the share of the six indices whose interval at level L covers the closed-form value, with
the median and 95 % quantile over the seeds of the largest error. It is the evidence
behind :data:`marc.studies.sensitivity.MIN_BASE_SAMPLES`, the fewest N from which the
intervals cover as often as they claim; the refusal below it is switched off here to
measure below it.
"""

from __future__ import annotations

import argparse

import numpy as np

from marc.studies import sensitivity
from marc.studies.distributions import Uniform
from marc.studies.sampling import saltelli

A, B = 7.0, 0.1
V1, V2 = 0.5 * (1 + B * np.pi**4 / 5) ** 2, A**2 / 8
V13 = B**2 * np.pi**8 * (1 / 18 - 1 / 50)
S1 = np.array([V1, V2, 0.0]) / (V1 + V2 + V13)
ST = np.array([V1 + V13, V2, V13]) / (V1 + V2 + V13)
KEYS = {k: Uniform(-np.pi, np.pi) for k in ("x1", "x2", "x3")}


def ishigami(x: np.ndarray) -> np.ndarray:
    """The Ishigami function of the rows of ``x``, shape (rows, 3)."""
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def coverage(n_base: int, repeat: int, level: float) -> tuple[float, float, float, float]:
    """Coverage of S1 and ST, and the median and 95 % quantile of the largest error.

    Parameters
    ----------
    n_base : int
        Base samples N, a power of two.
    repeat : int
        Seeds.
    level : float
        Confidence level of the intervals.

    Returns
    -------
    tuple of float
        ``(covered S1, covered ST, median error, 95 % error)``.
    """
    covered_s1, covered_st, errors = [], [], []
    for seed in range(repeat):
        design = saltelli(KEYS, n_base, seed)
        y = ishigami(design.samples[list(KEYS)].to_numpy())
        df = sensitivity.sobol_indices(design.problem, y, conf_level=level, seed=seed + 1)
        covered_s1.append(np.mean(np.abs(df["S1"] - S1) <= df["S1_conf"]))
        covered_st.append(np.mean(np.abs(df["ST"] - ST) <= df["ST_conf"]))
        errors.append(np.abs(np.r_[df["S1"] - S1, df["ST"] - ST]).max())
    return (float(np.mean(covered_s1)), float(np.mean(covered_st)),
            float(np.median(errors)), float(np.quantile(errors, 0.95)))


def main() -> None:
    """Print the coverage table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=100, help="seeds per N")
    parser.add_argument("--level", type=float, default=0.95, help="confidence level")
    args = parser.parse_args()
    sensitivity.MIN_BASE_SAMPLES = 2                  # measure below the refusal too
    print(f"{'N':>6} {'S1 covered':>10} {'ST covered':>10} {'median err':>10} "
          f"{'95% err':>8}")
    for n_base in (16, 32, 64, 128, 256, 1024):
        s1, st, median, q95 = coverage(n_base, args.repeat, args.level)
        print(f"{n_base:>6} {s1:>10.2f} {st:>10.2f} {median:>10.3f} {q95:>8.3f}")


if __name__ == "__main__":
    main()
