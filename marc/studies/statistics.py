"""Statistics over a study's samples: spread and claims (the sensitivity indices are in
:mod:`marc.studies.sensitivity`).

* :func:`summarize`: median and 5 % and 95 % quantiles of a metric, failed rows (NaN)
  counted apart;
* :func:`claim_probability`: the probability that a claim holds, failed rows counting as
  failures, with a Clopper-Pearson interval; :func:`check_probability` for thresholds;
* :func:`inert_keys`: keys whose variation moves no metric (a key that never reaches the
  simulation), for a warning;
* :func:`ecdf`: the empirical CDF, for figures.

Symbols: N base samples and D keys in Saltelli's design; r trajectories and p levels in
Morris's; S1 first-order and ST total-order Sobol' indices; ``mu_star`` the mean absolute
elementary effect and ``sigma`` the standard deviation of the elementary effects.
"""

from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import stats

__all__ = ["Summary", "ClaimProbability", "summarize", "claim_probability", "check_probability",
           "check_level", "inert_keys", "ecdf"]

class Summary(NamedTuple):
    """A metric's spread over a study's samples.

    Attributes
    ----------
    median, q05, q95 : float
        Median and 5 % and 95 % quantiles of the rows that did not fail (linear
        interpolation, Hyndman and Fan's type 7); NaN if every row failed.
    n_ok : int
        Rows that did not fail.
    n_failed : int
        Failed rows (NaN).
    """

    median: float
    q05: float
    q95: float
    n_ok: int
    n_failed: int


class ClaimProbability(NamedTuple):
    """Probability that a claim holds, with its confidence interval.

    Attributes
    ----------
    estimate : float
        Share of the rows in which the claim holds (failed rows count as failures).
    low, high : float
        Ends of the Clopper-Pearson (exact binomial) interval at the confidence level asked.
    n_true : int
        Rows in which the claim holds.
    n : int
        All rows, failed ones included.
    """

    estimate: float
    low: float
    high: float
    n_true: int
    n: int


def _values(field: str, values: ArrayLike) -> np.ndarray:
    """``values`` as a flat float array (None as NaN), or a ValueError on infinities."""
    x = np.asarray(values, dtype=float).ravel()
    n_inf = int(np.isinf(x).sum())
    if n_inf:
        raise ValueError(f"{field}: {n_inf} infinite entries; expected finite values, "
                         "NaN for failed rows")
    return x


def summarize(values: ArrayLike) -> Summary:
    """Median and 5 % and 95 % quantiles, ignoring failed rows.

    Parameters
    ----------
    values : array_like
        A metric's value in each row [unit of the metric]; NaN (or None) marks a failed
        row.

    Returns
    -------
    Summary
        ``(median, q05, q95, n_ok, n_failed)``.

    Raises
    ------
    ValueError
        If a value is infinite.
    """
    x = _values("values", values)
    ok = x[~np.isnan(x)]
    if not ok.size:
        return Summary(math.nan, math.nan, math.nan, 0, x.size)
    q05, median, q95 = np.quantile(ok, [0.05, 0.5, 0.95])
    return Summary(float(median), float(q05), float(q95), ok.size, x.size - ok.size)


def check_probability(p: float, where: str) -> float:
    """``p`` as a float if it is a probability, else a ValueError.

    Parameters
    ----------
    p : float
        A probability, such as the threshold of a claim (``probability: 0.95``).
    where : str
        Its path, that the error message starts with (``claims.settles.probability``).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        One line naming ``where``, the value and the interval [0, 1].
    """
    if isinstance(p, (bool, np.bool_)) or not isinstance(p, numbers.Real) \
            or not 0 <= p <= 1:
        raise ValueError(f"{where}: {p!r} is not in [0, 1]; expected a probability")
    return float(p)


def check_level(conf_level: float) -> float:
    """``conf_level`` if it is in (0, 1), else a ValueError naming it."""
    if check_probability(conf_level, "conf_level") in (0.0, 1.0):
        raise ValueError(f"conf_level: {conf_level!r} is not in (0, 1); "
                         "expected a confidence level such as 0.95")
    return float(conf_level)


def claim_probability(ok: ArrayLike, conf_level: float = 0.95) -> ClaimProbability:
    """Probability that a claim holds; failed rows count as failures.

    The interval is Clopper and Pearson's exact binomial interval
    (:meth:`scipy.stats.binomtest` ``proportion_ci(method="exact")``): it covers the
    true probability at least ``conf_level`` of the time for any number of rows, so a
    claim that held in every row still gets a lower end below 1.

    Parameters
    ----------
    ok : array_like
        Whether the claim holds in each row: True, False, or None (or NaN, pandas.NA)
        for a row that failed to run.
    conf_level : float
        Confidence level of the interval, in (0, 1).

    Returns
    -------
    ClaimProbability
        ``(estimate, low, high, n_true, n)``.

    Raises
    ------
    ValueError
        If ``ok`` is empty or holds anything else, or ``conf_level`` is not in (0, 1).
    """
    level = check_level(conf_level)
    flat = np.asarray(ok, dtype=object).ravel()
    if not flat.size:
        raise ValueError("ok: no rows; expected one outcome per row")
    n_true = 0
    for i, v in enumerate(flat):
        if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
            continue
        if not isinstance(v, (bool, np.bool_)):
            raise ValueError(f"ok: {v!r} (row {i}) is not a bool; "
                             "expected True, False or None for a failed row")
        n_true += bool(v)
    ci = stats.binomtest(n_true, flat.size).proportion_ci(confidence_level=level,
                                                          method="exact")
    return ClaimProbability(n_true / flat.size, float(ci.low), float(ci.high), n_true,
                            flat.size)


def inert_keys(samples: pd.DataFrame, metrics: pd.DataFrame,
               rtol: float = 1e-9) -> list[str]:
    """Keys whose variation moves no metric, for a warning.

    A key is inert when every pair of rows that differ in that key alone (the same values
    of every other key, and the same ``controller``) has every metric within ``rtol``
    times the metric's range over that controller's rows. Saltelli's and Morris's designs
    hold such pairs for every key; a plain draw holds none. Failed rows (NaN) are
    skipped. Runs seeded alike (common random numbers) give an inert key's pairs equal
    metrics; runs with their own noise seeds differ by the noise.

    Parameters
    ----------
    samples : pandas.DataFrame
        The design's values: ``sample`` and one column per key.
    metrics : pandas.DataFrame
        One row per sample (and controller): ``sample``, optionally ``controller``, and
        numeric metric columns (bools count as 0 and 1).
    rtol : float
        Largest change of a metric, relative to its range, that counts as none.

    Returns
    -------
    list of str
        The inert keys, in the order of the columns of ``samples``.

    Raises
    ------
    ValueError
        If a column is missing or not numeric, a metric row names no sample, or some key
        has no pair of rows that differ in it alone.
    """
    if "sample" not in samples.columns or "sample" not in metrics.columns:
        raise ValueError("samples, metrics: no 'sample' column; expected it in both")
    keys = [c for c in samples.columns if c != "sample"]
    by = ["controller"] if "controller" in metrics.columns else []
    names = [c for c in metrics.columns if c not in ("sample", *by)]
    for name in names:
        if name in keys or not pd.api.types.is_numeric_dtype(metrics[name]):
            raise ValueError(f"metrics.{name}: dtype {metrics[name].dtype} or a key's name; "
                             "expected a numeric metric")
    unknown = ~metrics["sample"].isin(samples["sample"])
    if unknown.any():
        raise ValueError(f"metrics.sample: {int(unknown.sum())} rows name no sample; "
                         "expected samples of the design")
    table = metrics.merge(samples, on="sample", validate="many_to_one")
    values = table[names].astype(float)
    if by:
        per = values.groupby(table["controller"])
        scale = per.transform("max") - per.transform("min")
    else:
        scale = values.max() - values.min()
    inert = []
    for key in keys:
        group = [c for c in keys if c != key] + by
        ids = table.groupby(group, dropna=False, sort=False).ngroup() if group else \
            pd.Series(0, index=table.index)
        paired = (table[key].groupby(ids).transform("nunique") >= 2).to_numpy()
        if not paired.any():
            raise ValueError(f"samples: no two rows differ in {key!r} alone; expected a "
                             "one-at-a-time design (saltelli or morris)")
        per = values.groupby(ids)
        spread = per.transform("max") - per.transform("min")
        if not (spread > rtol * scale).to_numpy()[paired].any():
            inert.append(key)
    return inert


def ecdf(values: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Empirical CDF of the rows that did not fail, for a step plot.

    Parameters
    ----------
    values : array_like
        A metric's value in each row; NaN (or None) marks a failed row.

    Returns
    -------
    x : numpy.ndarray
        The values, sorted, shape (n_ok,).
    p : numpy.ndarray
        Share of the values <= each, ``(1, ..., n_ok) / n_ok``; draw with
        ``step(x, p, where="post")``.

    Raises
    ------
    ValueError
        If a value is infinite.
    """
    x = _values("values", values)
    x = np.sort(x[~np.isnan(x)])
    return x, np.arange(1, x.size + 1) / x.size
