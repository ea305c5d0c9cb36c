"""Sample designs over a study's keys: draws, Saltelli, Morris.

Every design is made in the unit hypercube, one coordinate per key, and each coordinate is
then mapped through its key's inverse CDF (:meth:`~marc.studies.distributions.Uniform.ppf`),
so the points follow the keys' distributions and stay independent across keys.

* :func:`draw`: ``n`` points for the spread of the metrics and the probability of claims,
  as scrambled Sobol' points, a Latin hypercube or plain pseudorandom numbers;
* :func:`saltelli`: Saltelli's design for Sobol' indices
  (:func:`marc.studies.statistics.sobol_indices`);
* :func:`morris`: Morris's one-at-a-time trajectories for screening
  (:func:`marc.studies.statistics.morris_indices`);
* :func:`noise_seeds`: one seed per sample for the run's own noise (the scenario's
  ``seed``), independent of the design's stream.

The same arguments give the same points, bit for bit, on the same NumPy, SciPy and SALib.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
import pandas as pd
from SALib.sample import morris as salib_morris
from SALib.sample import sobol as salib_sobol
from scipy.stats import qmc

from marc.studies.distributions import DISTRIBUTIONS, Dist

__all__ = ["METHODS", "MAX_MORRIS_LEVELS", "Design", "draw", "noise_seeds", "saltelli", "morris"]

METHODS = ("sobol", "lhs", "random")
"""The sampling methods of :func:`draw`."""


@dataclass(frozen=True, eq=False)
class Design:
    """A SALib design: problem, unit-cube points and values.

    Attributes
    ----------
    problem : dict
        SALib's problem: ``num_vars``, ``names`` (the keys, in order) and ``bounds`` (the
        unit interval for every key, since the keys' distributions are applied by their
        ppf and not by SALib).
    unit : numpy.ndarray
        The points in the unit hypercube, shape (n, num_vars), in SALib's order: the ``X``
        that SALib's analysis takes.
    samples : pandas.DataFrame
        One row per point: ``sample`` (0 to n - 1) and one column per key, the values.
    """

    problem: dict
    unit: np.ndarray
    samples: pd.DataFrame


def _check_dists(dists: dict[str, Dist]) -> None:
    """Raise a ValueError unless ``dists`` maps column names to distributions."""
    if not isinstance(dists, dict) or not dists:
        raise ValueError(f"dists: {dists!r} is not a non-empty dict; "
                         "expected a distribution per key")
    for key, dist in dists.items():
        if not isinstance(key, str) or not key or key == "sample":
            raise ValueError(f"dists: key {key!r} is not a column name; "
                             "expected a dotted scenario key other than 'sample'")
        if not isinstance(dist, tuple(DISTRIBUTIONS.values())):
            raise ValueError(f"dists.{key}: {dist!r} is not a distribution; expected one of "
                             f"{', '.join(c.__name__ for c in DISTRIBUTIONS.values())}")


def _check_integer(field: str, value: int, least: int) -> int:
    """``value`` if it is an integer >= ``least``, else a ValueError naming ``field``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or value < least:
        raise ValueError(f"{field}: {value!r} is not an integer >= {least}; "
                         f"expected an integer >= {least}")
    return int(value)


def _check_power_of_two(field: str, n: int) -> None:
    """Raise a ValueError naming ``field`` and the nearest powers unless ``n`` is one."""
    if n & (n - 1):
        lower = 1 << (n.bit_length() - 1)
        raise ValueError(f"{field}: {n} is not a power of two; expected a power of two for "
                         f"Sobol' points (nearest: {lower} or {2 * lower})")


def _problem(dists: dict[str, Dist]) -> dict:
    """SALib's problem over the unit hypercube, one coordinate per key."""
    return {"num_vars": len(dists), "names": list(dists), "bounds": [[0.0, 1.0]] * len(dists)}


def _table(dists: dict[str, Dist], unit: np.ndarray) -> pd.DataFrame:
    """One row per point of ``unit``: ``sample`` and each key's value at its coordinate."""
    columns = {"sample": np.arange(len(unit))}
    columns.update({key: dist.ppf(unit[:, j]) for j, (key, dist) in enumerate(dists.items())})
    return pd.DataFrame(columns)


def draw(dists: dict[str, Dist], n: int, method: str, seed: int) -> pd.DataFrame:
    """Draw ``n`` samples of the keys from their distributions.

    Parameters
    ----------
    dists : dict of str to Dist
        The distribution of each key (a dotted scenario key such as ``plant.J``).
    n : int
        Number of samples; a power of two for ``sobol``.
    method : {"sobol", "lhs", "random"}
        Scrambled Sobol' points (:class:`scipy.stats.qmc.Sobol`), a Latin hypercube
        (:class:`scipy.stats.qmc.LatinHypercube`, one point per stratum of each key) or
        independent pseudorandom numbers (:func:`numpy.random.default_rng`).
    seed : int
        Seed of the scrambling or the draw, >= 0.

    Returns
    -------
    pandas.DataFrame
        One row per sample: ``sample`` (0 to n - 1), then one column per key in the order
        of ``dists``.

    Raises
    ------
    ValueError
        If a distribution, ``n``, ``method`` or ``seed`` is not valid, or ``n`` is not a
        power of two for ``sobol`` (the message suggests the nearest powers).
    """
    _check_dists(dists)
    n = _check_integer("n", n, 1)
    rng = np.random.default_rng(_check_integer("seed", seed, 0))
    if method == "sobol":
        _check_power_of_two("n", n)
        unit = qmc.Sobol(len(dists), scramble=True, seed=rng).random(n)
    elif method == "lhs":
        unit = qmc.LatinHypercube(len(dists), seed=rng).random(n)
    elif method == "random":
        unit = rng.random((n, len(dists)))
    else:
        raise ValueError(f"method: {method!r} is not a sampling method; expected one of "
                         f"{', '.join(METHODS)}")
    return _table(dists, unit)


def noise_seeds(seed: int, n: int) -> np.ndarray:
    """One seed per sample for the runs' noise, derived from ``seed``.

    Each is drawn from its own child of ``numpy.random.SeedSequence(seed)``
    (``spawn(n)``), so the seeds are reproducible, differ between samples and are
    independent of the design's stream made from the same ``seed``. For Sobol' indices,
    give every row of a design the same noise seed instead (common random numbers), so
    the metric varies with the keys alone.

    Parameters
    ----------
    seed : int
        The study's seed, >= 0.
    n : int
        Number of samples, >= 0.

    Returns
    -------
    numpy.ndarray
        Shape (n,), int64 seeds in [0, 2**63).
    """
    children = np.random.SeedSequence(_check_integer("seed", seed, 0)).spawn(
        _check_integer("n", n, 0))
    return np.array([c.generate_state(1, np.uint64)[0] >> np.uint64(1) for c in children],
                    dtype=np.int64)


def saltelli(dists: dict[str, Dist], n_base: int, seed: int,
             second_order: bool = False) -> Design:
    """Saltelli's design for the Sobol' indices of the keys.

    SALib's ``SALib.sample.sobol.sample`` (Saltelli's extension of scrambled Sobol'
    points) over the unit hypercube, mapped through each key's ppf.

    Parameters
    ----------
    dists : dict of str to Dist
        The distribution of each key.
    n_base : int
        Number of base samples N, a power of two.
    seed : int
        Seed of the scrambling, >= 0.
    second_order : bool
        Also make the rows that second-order indices need.

    Returns
    -------
    Design
        ``N * (D + 2)`` rows for D keys, or ``N * (2 D + 2)`` with ``second_order``, in
        the order :func:`marc.studies.statistics.sobol_indices` expects their metrics.

    Raises
    ------
    ValueError
        If a distribution, ``n_base`` or ``seed`` is not valid, or ``n_base`` is not a
        power of two (the message suggests the nearest powers).

    Notes
    -----
    A :class:`~marc.studies.distributions.Choice` key enters the design as a uniform
    coordinate mapped by its ppf, so the metric is a step function of that coordinate.
    Its indices are then those of the key as a discrete variable with its weights (S1:
    the share of the metric's variance explained by which value the key takes); the
    estimators stay consistent but converge more slowly than for a smooth response, as
    the confidence columns show. Rows that differ only in a coordinate that maps to the
    same value add nothing to that key's indices, as they should.
    """
    _check_dists(dists)
    n_base = _check_integer("n_base", n_base, 1)
    _check_power_of_two("n_base", n_base)
    rng = np.random.default_rng(_check_integer("seed", seed, 0))
    problem = _problem(dists)
    unit = salib_sobol.sample(problem, n_base, calc_second_order=second_order, seed=rng)
    return Design(problem, unit, _table(dists, unit))


MAX_MORRIS_LEVELS = 100
"""Most grid levels p of Morris's design (SALib's examples use 4 to 10; SALib's sampler
allocates memory with p, so 10^9 levels took 4 GB)."""


def morris(dists: dict[str, Dist], trajectories: int, levels: int, seed: int) -> Design:
    """Morris's one-at-a-time trajectories for screening the keys.

    SALib's ``SALib.sample.morris.sample`` on a grid of ``levels`` levels in the unit
    hypercube. Level ``i`` of a key stands for its quantile ``(i + 1/2) / levels``, the
    midpoint of the i-th of ``levels`` equal slices of probability, so unbounded
    distributions stay finite.

    Parameters
    ----------
    dists : dict of str to Dist
        The distribution of each key.
    trajectories : int
        Number of trajectories r, >= 2 (the spread sigma needs two elementary effects).
    levels : int
        Number of grid levels p, even and >= 2 (SALib's design is biased otherwise).
    seed : int
        Seed of the trajectories, >= 0.

    Returns
    -------
    Design
        ``r * (D + 1)`` rows for D keys; :func:`marc.studies.statistics.morris_indices`
        takes its ``problem`` and ``unit`` with the metrics.

    Raises
    ------
    ValueError
        If a distribution, ``trajectories``, ``levels`` or ``seed`` is not valid.
    """
    _check_dists(dists)
    trajectories = _check_integer("trajectories", trajectories, 2)
    levels = _check_integer("levels", levels, 2)
    if levels > MAX_MORRIS_LEVELS:
        raise ValueError(f"levels: {levels} is more than {MAX_MORRIS_LEVELS}; expected an even "
                         f"number of grid levels, at most {MAX_MORRIS_LEVELS} (typically 4 "
                         f"to 10)")
    if levels % 2:
        raise ValueError(f"levels: {levels} is odd; expected an even number of levels")
    rng = np.random.default_rng(_check_integer("seed", seed, 0))
    problem = _problem(dists)
    unit = salib_morris.sample(problem, trajectories, num_levels=levels, seed=rng)
    quantiles = (np.rint(unit * (levels - 1)) + 0.5) / levels
    return Design(problem, unit, _table(dists, quantiles))
