"""Sensitivity indices of a study's metrics: Sobol' first- and total-order indices from
Saltelli's design and Morris screening, both by SALib, as tidy tables.

Symbols: N base samples and D keys in Saltelli's design; r trajectories and p levels in
Morris's; S1 first-order and ST total-order Sobol' indices; ``mu_star`` the mean absolute
elementary effect and ``sigma`` the standard deviation of the elementary effects.
"""

from __future__ import annotations

import numbers

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from SALib.analyze import morris as salib_morris
from SALib.analyze import sobol as salib_sobol

from marc.studies.statistics import check_level

__all__ = ["MIN_BASE_SAMPLES", "sobol_indices", "sobol_second_order", "morris_indices",
           "most_influential"]


MIN_BASE_SAMPLES = 64
"""Fewest base samples N that :func:`sobol_indices` accepts, a rule of thumb. Every index
and its bootstrap interval are estimated from the N base samples, whatever the number of
keys; with fewer, the intervals of the Ishigami function's indices (resamples of N rows)
cover the true values less often than their confidence level claims
(``benchmarks/sobol_coverage.py`` measures it)."""


def _names(problem: dict) -> list[str]:
    """The parameter names of a SALib problem, or a ValueError if it is malformed."""
    names = problem.get("names") if isinstance(problem, dict) else None
    if not isinstance(names, list) or not names or problem.get("num_vars") != len(names):
        raise ValueError(f"problem: {problem!r} is not a SALib problem; expected num_vars "
                         "and as many names (Design.problem)")
    return names


def _metric(Y: ArrayLike) -> np.ndarray:
    """``Y`` as a flat float array, or a ValueError if it is not finite or is constant."""
    y = np.asarray(Y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"Y: shape {y.shape} is not one-dimensional; "
                         "expected one value per row of the design")
    n_bad = int((~np.isfinite(y)).sum())
    if n_bad:
        raise ValueError(f"Y: {n_bad} of {y.size} rows are NaN or infinite (failed runs); "
                         "expected every row of the design, since each enters the indices")
    if y.size and np.ptp(y) == 0:
        raise ValueError(f"Y: every row is {float(y[0])!r}; expected a metric that varies "
                         "(a constant has no variance to apportion)")
    return y


def _sobol(problem: dict, Y: ArrayLike, second_order: bool, num_resamples: int,
           conf_level: float, seed: int) -> dict:
    """SALib's Sobol' analysis after the checks of :func:`sobol_indices`."""
    names = _names(problem)
    y = _metric(Y)
    rows = 2 * len(names) + 2 if second_order else len(names) + 2
    n_base = y.size // rows
    # saltelli() makes N a power of two, which also tells the two layouts apart
    if y.size % rows or n_base & (n_base - 1):
        raise ValueError(f"Y: {y.size} rows are not N * {rows} with N a power of two for "
                         f"{len(names)} keys{' with second order' if second_order else ''}; "
                         "expected the rows of saltelli() with the same second_order")
    if n_base < MIN_BASE_SAMPLES:
        raise ValueError(f"Y: {y.size} rows are {n_base} base samples, fewer than "
                         f"SALib needs for the indices asked; expected N >= "
                         f"{MIN_BASE_SAMPLES} base samples ({MIN_BASE_SAMPLES * rows} rows)")
    if isinstance(num_resamples, bool) or not isinstance(num_resamples, numbers.Integral) \
            or num_resamples < 2:
        raise ValueError(f"num_resamples: {num_resamples!r} is not an integer >= 2; "
                         "expected the number of bootstrap resamples")
    # SALib takes a falsy seed (0) as no seed: a Generator is never falsy
    return salib_sobol.analyze(problem, y, calc_second_order=second_order,
                               num_resamples=num_resamples, conf_level=check_level(conf_level),
                               seed=np.random.default_rng(seed))


def sobol_indices(problem: dict, Y: ArrayLike, second_order: bool = False,
                  num_resamples: int = 100, conf_level: float = 0.95,
                  seed: int = 0) -> pd.DataFrame:
    """First- and total-order Sobol' indices of a metric.

    Parameters
    ----------
    problem : dict
        The design's SALib problem (:attr:`marc.studies.sampling.Design.problem`).
    Y : array_like
        Shape (rows,): the metric in each row of the design of
        :func:`marc.studies.sampling.saltelli`, in its order; no row may have failed.
    second_order : bool
        Whether the design was made with ``second_order``.
    num_resamples : int
        Bootstrap resamples for the confidence intervals.
    conf_level : float
        Confidence level of the intervals, in (0, 1).
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    pandas.DataFrame
        One row per key: ``parameter``, ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (the
        ``_conf`` columns are half-widths of the intervals).

    Raises
    ------
    ValueError
        If ``Y`` has a failed (NaN) row, is constant, is not N (D + 2) rows (N (2 D + 2)
        with ``second_order``) with N a power of two, or has fewer than
        :data:`MIN_BASE_SAMPLES` base samples ("fewer than SALib needs for the indices
        asked").
    """
    S = _sobol(problem, Y, second_order, num_resamples, conf_level, seed)
    return pd.DataFrame({"parameter": problem["names"],
                         **{c: np.asarray(S[c], dtype=float)
                            for c in ("S1", "S1_conf", "ST", "ST_conf")}})


def sobol_second_order(problem: dict, Y: ArrayLike, num_resamples: int = 100,
                       conf_level: float = 0.95, seed: int = 0) -> pd.DataFrame:
    """Second-order Sobol' indices of a metric, per pair of keys.

    Parameters
    ----------
    problem : dict
        The design's SALib problem (:attr:`marc.studies.sampling.Design.problem`).
    Y : array_like
        Shape (rows,): the metric in each row of a design of
        :func:`marc.studies.sampling.saltelli` made with ``second_order=True``.
    num_resamples : int
        Bootstrap resamples for the confidence intervals.
    conf_level : float
        Confidence level of the intervals, in (0, 1).
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    pandas.DataFrame
        ``parameter_1``, ``parameter_2``, ``S2``, ``S2_conf``, for each pair in the order
        of the keys.

    Raises
    ------
    ValueError
        As :func:`sobol_indices`.
    """
    S = _sobol(problem, Y, True, num_resamples, conf_level, seed)
    names = problem["names"]
    pairs = [(j, k) for j in range(len(names)) for k in range(j + 1, len(names))]
    return pd.DataFrame({"parameter_1": [names[j] for j, _ in pairs],
                         "parameter_2": [names[k] for _, k in pairs],
                         "S2": [float(S["S2"][j, k]) for j, k in pairs],
                         "S2_conf": [float(S["S2_conf"][j, k]) for j, k in pairs]})


def morris_indices(problem: dict, X: ArrayLike, Y: ArrayLike, levels: int = 4,
                   num_resamples: int = 100, conf_level: float = 0.95,
                   seed: int = 0) -> pd.DataFrame:
    """Morris screening measures of a metric.

    Elementary effects are the metric's change over one step of the unit grid divided by
    the step (SALib's Delta = p / (2 (p - 1))): for a metric ``c * x`` of a key uniform
    on [low, high], with the levels at the quantile midpoints of
    :func:`marc.studies.sampling.morris`, every effect is
    ``c * (high - low) * (p - 1) / p``. Compare keys by rank, not by value.

    Parameters
    ----------
    problem : dict
        The design's SALib problem (:attr:`marc.studies.sampling.Design.problem`).
    X : array_like
        Shape (rows, D): the design's unit points (:attr:`~marc.studies.sampling.Design.unit`).
    Y : array_like
        Shape (rows,): the metric in each row, in the design's order; no row may have
        failed.
    levels : int
        The levels p the design was made with.
    num_resamples : int
        Bootstrap resamples for the confidence interval of ``mu_star``.
    conf_level : float
        Confidence level of the interval, in (0, 1).
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    pandas.DataFrame
        One row per key: ``parameter``, ``mu`` (mean effect; far below ``mu_star`` when
        effects differ in sign), ``mu_star``, ``mu_star_conf`` (half-width) and ``sigma``
        (interactions or non-linearity) [unit of the metric].

    Raises
    ------
    ValueError
        If ``X`` is not the unit points of a design of ``problem`` with at least two
        trajectories, or ``Y`` does not match it, has a failed row or is constant.
    """
    names = _names(problem)
    x = np.asarray(X, dtype=float)
    y = _metric(Y)
    if x.ndim != 2 or x.shape[1] != len(names) or not ((x >= 0) & (x <= 1)).all():
        raise ValueError(f"X: shape {x.shape} or values outside [0, 1]; expected the "
                         f"design's unit points, shape (rows, {len(names)}) (Design.unit)")
    grid = x * (levels - 1)
    if not np.allclose(grid, np.rint(grid)):
        raise ValueError(f"levels: {levels!r} does not match the grid of X; expected the "
                         "levels the design was made with")
    if y.size != len(x) or y.size % (len(names) + 1) or y.size < 2 * (len(names) + 1):
        raise ValueError(f"Y: {y.size} rows for {len(x)} points; expected one per point, "
                         f"at least two trajectories of {len(names) + 1}")
    S = salib_morris.analyze(problem, x, y, num_resamples=num_resamples,
                             conf_level=check_level(conf_level), num_levels=levels,
                             seed=np.random.default_rng(seed))
    return pd.DataFrame({"parameter": names,
                         **{c: np.asarray(S[c], dtype=float)
                            for c in ("mu", "mu_star", "mu_star_conf", "sigma")}})


def most_influential(df: pd.DataFrame, k: int) -> list[str]:
    """The ``k`` keys of largest ``mu_star`` or ``ST``.

    ``mu_star`` in a table of :func:`morris_indices`, ``ST`` in one of
    :func:`sobol_indices`.

    Parameters
    ----------
    df : pandas.DataFrame
        A table of :func:`morris_indices` or :func:`sobol_indices`.
    k : int
        How many keys, >= 1 (all of them if there are fewer).

    Returns
    -------
    list of str
        Their names, the most influential first (ties in the table's order).

    Raises
    ------
    ValueError
        If ``k`` is not a positive integer or ``df`` has neither column.
    """
    if isinstance(k, bool) or not isinstance(k, numbers.Integral) or k < 1:
        raise ValueError(f"k: {k!r} is not an integer >= 1; expected how many keys")
    column = next((c for c in ("mu_star", "ST") if c in df.columns), None)
    if column is None or "parameter" not in df.columns:
        raise ValueError(f"df: columns {list(df.columns)!r}; expected parameter and mu_star "
                         "(morris_indices) or ST (sobol_indices)")
    ranked = df.sort_values(column, ascending=False, kind="stable")
    return ranked["parameter"].head(k).tolist()
