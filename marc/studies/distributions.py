"""Distributions of the keys a study varies, and their YAML form.

Each distribution is a frozen dataclass that checks its fields when it is made and maps
uniform samples ``u`` in [0, 1) to values by its inverse CDF (:meth:`~Uniform.ppf`), so one
uniform design (Sobol' points, a Latin hypercube, Saltelli's or Morris's design) serves
every distribution. Values are in the unit of the key they vary (SI, as in the scenario).

YAML form, read by :func:`from_spec`, under a study's ``vary`` mapping of dotted keys::

    vary:
      plant.J: {uniform: [10e-4, 40e-4]}                     # [low, high]
      plant.D: {log_uniform: [1e-3, 3e-2]}                   # [low, high]
      plant.coulomb: {normal: [0.02, 0.002]}                 # [mean, std]
      plant.U: {truncated_normal: [0.1, 0.02, 0.05, 0.15]}   # [mean, std, low, high]
      trajectory.move_time: {choice: [0.5, 1.0, 2.0]}        # values, equally likely
      plant.coupling.stiffness:                              # the long form
        dist: choice
        values: [400, 800, 1600]
        weights: [1, 2, 1]                                   # relative, any positive sum

The short form is a mapping with one key, the distribution's name, whose value lists the
fields in the order of the table below (``choice``: the values). The long form names the
distribution under ``dist`` and each field by name; it is the only form that takes
``weights``.

====================  ==========================  ===================================
name                  fields                      requirement
====================  ==========================  ===================================
``uniform``           low, high                   low < high
``log_uniform``       low, high                   0 < low < high
``normal``            mean, std                   std > 0
``truncated_normal``  mean, std, low, high        std > 0, low < high
``choice``            values, weights (optional)  values all numbers, all strings or
                                                  all booleans; one weight >= 0 per
                                                  value, with a positive sum
====================  ==========================  ===================================

A field that takes a number takes a finite real: not a YAML ``true``, and not a string, so
read the file with :mod:`marc.typed_yaml`, which reads ``10e-4`` as a float where plain
YAML 1.1 reads a string. Each error is one ValueError line naming the field's path, its
value and what was expected::

    vary.plant.J.high: 0.001 is not above low (0.004); expected low < high
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

__all__ = ["Uniform", "LogUniform", "Normal", "TruncatedNormal", "Choice", "Dist",
           "DISTRIBUTIONS", "from_spec"]


def _number(field: str, value: Any) -> float:
    """``value`` as a float, or a ValueError naming ``field`` if not a finite real."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{field}: {value!r} is not a number; expected a finite real number")
    if not math.isfinite(value):
        raise ValueError(f"{field}: {value!r} is not finite; expected a finite real number")
    return float(value)


def _set_numbers(obj: Any, *fields: str) -> None:
    """Check the named fields of a frozen dataclass and store them as floats."""
    for field in fields:
        object.__setattr__(obj, field, _number(field, getattr(obj, field)))


def _check_order(low: float, high: float) -> None:
    """Raise a ValueError naming ``high`` unless ``low < high``."""
    if not low < high:
        raise ValueError(f"high: {high!r} is not above low ({low!r}); expected low < high")
    if not math.isfinite(high - low):
        raise ValueError(f"high: {high!r} is so far from low ({low!r}) that the width "
                         f"overflows; expected high - low below {sys.float_info.max:.4g}")


def _check_std(std: float) -> None:
    """Raise a ValueError naming ``std`` unless it is positive."""
    if not std > 0:
        raise ValueError(f"std: {std!r} is not positive; expected a standard deviation > 0")


def _unit(u: ArrayLike) -> np.ndarray:
    """``u`` as a float array, or a ValueError if any entry is outside [0, 1]."""
    u = np.asarray(u, dtype=float)
    bad = u[~((u >= 0) & (u <= 1))]
    if bad.size:
        raise ValueError(f"u: {float(bad[0])!r} is outside [0, 1]; "
                         "expected uniform samples in [0, 1)")
    return u


@dataclass(frozen=True)
class Uniform:
    """Uniform on [low, high].

    Attributes
    ----------
    low, high : float
        Ends of the interval, ``low < high`` [unit of the key].
    """

    low: float
    high: float

    def __post_init__(self) -> None:
        _set_numbers(self, "low", "high")
        _check_order(self.low, self.high)

    @property
    def support(self) -> tuple[float, float]:
        """The interval (low, high) the values lie in [unit of the key]."""
        return self.low, self.high

    def ppf(self, u: ArrayLike) -> np.ndarray:
        """Values at the quantiles ``u`` (the inverse CDF).

        Parameters
        ----------
        u : array_like
            Uniform samples in [0, 1), any shape.

        Returns
        -------
        numpy.ndarray
            Values, shaped as ``u`` [unit of the key].
        """
        return stats.uniform(loc=self.low, scale=self.high - self.low).ppf(_unit(u))


@dataclass(frozen=True)
class LogUniform:
    """Log-uniform (reciprocal) on [low, high]: ``log(x)`` is uniform.

    Attributes
    ----------
    low, high : float
        Ends of the interval, ``0 < low < high`` [unit of the key].
    """

    low: float
    high: float

    def __post_init__(self) -> None:
        _set_numbers(self, "low", "high")
        if not self.low > 0:
            raise ValueError(f"low: {self.low!r} is not positive; expected 0 < low < high")
        _check_order(self.low, self.high)

    @property
    def support(self) -> tuple[float, float]:
        """The interval (low, high) the values lie in [unit of the key]."""
        return self.low, self.high

    def ppf(self, u: ArrayLike) -> np.ndarray:
        """Values at the quantiles ``u`` (the inverse CDF).

        Parameters
        ----------
        u : array_like
            Uniform samples in [0, 1), any shape.

        Returns
        -------
        numpy.ndarray
            Values, shaped as ``u`` [unit of the key].
        """
        return stats.loguniform(self.low, self.high).ppf(_unit(u))


@dataclass(frozen=True)
class Normal:
    """Normal (Gaussian) with a mean and a standard deviation.

    Attributes
    ----------
    mean : float
        Mean [unit of the key].
    std : float
        Standard deviation, > 0 [unit of the key].
    """

    mean: float
    std: float

    def __post_init__(self) -> None:
        _set_numbers(self, "mean", "std")
        _check_std(self.std)

    @property
    def support(self) -> tuple[float, float]:
        """The interval (-inf, inf) the values lie in."""
        return -math.inf, math.inf

    def ppf(self, u: ArrayLike) -> np.ndarray:
        """Values at the quantiles ``u`` (the inverse CDF).

        Parameters
        ----------
        u : array_like
            Uniform samples in [0, 1), any shape; 0 gives -inf.

        Returns
        -------
        numpy.ndarray
            Values, shaped as ``u`` [unit of the key].
        """
        return stats.norm(loc=self.mean, scale=self.std).ppf(_unit(u))


@dataclass(frozen=True)
class TruncatedNormal:
    """Normal truncated to [low, high].

    Attributes
    ----------
    mean : float
        Mean of the normal before truncation [unit of the key].
    std : float
        Standard deviation of the normal before truncation, > 0 [unit of the key].
    low, high : float
        Ends of the interval, ``low < high`` [unit of the key].
    """

    mean: float
    std: float
    low: float
    high: float

    def __post_init__(self) -> None:
        _set_numbers(self, "mean", "std", "low", "high")
        _check_std(self.std)
        _check_order(self.low, self.high)

    @property
    def support(self) -> tuple[float, float]:
        """The interval (low, high) the values lie in [unit of the key]."""
        return self.low, self.high

    def ppf(self, u: ArrayLike) -> np.ndarray:
        """Values at the quantiles ``u`` (the inverse CDF).

        Parameters
        ----------
        u : array_like
            Uniform samples in [0, 1), any shape.

        Returns
        -------
        numpy.ndarray
            Values, shaped as ``u`` [unit of the key].
        """
        # scipy's truncnorm takes the ends in standard deviations from the mean
        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return stats.truncnorm(a, b, loc=self.mean, scale=self.std).ppf(_unit(u))


@dataclass(frozen=True)
class Choice:
    """A discrete choice among values, with relative weights.

    Attributes
    ----------
    values : tuple
        The values, all numbers, all strings or all booleans (a list is stored as a tuple).
    weights : tuple of float or None
        One relative weight >= 0 per value, with a positive sum; None: equally likely.
    """

    values: tuple
    weights: tuple | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.values, (list, tuple)) or not self.values:
            raise ValueError(f"values: {self.values!r} is not a non-empty list; "
                             "expected a list of values")
        kinds = {"a boolean" if isinstance(v, (bool, np.bool_)) else
                 "a string" if isinstance(v, str) else
                 "a number" if isinstance(v, numbers.Real) else "other" for v in self.values}
        if "other" in kinds or len(kinds) > 1:
            raise ValueError(f"values: {list(self.values)!r} mixes kinds or holds other "
                             "objects; expected all numbers, all strings or all booleans")
        if kinds == {"a number"}:
            for v in self.values:
                _number("values", v)
        object.__setattr__(self, "values", tuple(self.values))
        if self.weights is None:
            return
        if not isinstance(self.weights, (list, tuple)):
            raise ValueError(f"weights: {self.weights!r} is not a list; "
                             "expected one weight per value")
        if len(self.weights) != len(self.values):
            raise ValueError(f"weights: {list(self.weights)!r} has {len(self.weights)} "
                             f"weights for {len(self.values)} values; expected one per value")
        weights = tuple(_number("weights", w) for w in self.weights)
        if min(weights) < 0:
            raise ValueError(f"weights: {list(self.weights)!r} has a negative weight "
                             f"({min(weights)!r}); expected weights >= 0")
        if not sum(weights) > 0:
            raise ValueError(f"weights: {list(self.weights)!r} sums to 0; "
                             "expected a positive sum")
        object.__setattr__(self, "weights", weights)

    def _weights(self) -> np.ndarray:
        """The weights over the largest (so that their sum cannot overflow, nor vanish)."""
        if self.weights is None:
            return np.ones(len(self.values))
        weights = np.array(self.weights, dtype=float)
        return weights / weights.max()

    @property
    def support(self) -> tuple:
        """The values that have a positive weight."""
        return tuple(v for v, w in zip(self.values, self._weights()) if w > 0)

    def ppf(self, u: ArrayLike) -> np.ndarray:
        """Values at the quantiles ``u`` (the inverse CDF).

        Value ``i`` is taken for ``u`` in ``[c[i-1], c[i])``, where ``c`` is the cumulative
        sum of the normalized weights: with ``u`` uniform, with probability ``weights[i]``
        over the sum of the weights. A value of weight 0 is never taken.

        Parameters
        ----------
        u : array_like
            Uniform samples in [0, 1), any shape.

        Returns
        -------
        numpy.ndarray
            Values, shaped as ``u``.
        """
        weights = self._weights()
        cdf = np.cumsum(weights) / weights.sum()
        last = np.flatnonzero(weights)[-1]
        cdf[last:] = 1.0                                 # rounding must not leave a gap
        index = np.minimum(np.searchsorted(cdf, _unit(u), side="right"), last)
        return np.asarray(self.values)[index]


Dist = Uniform | LogUniform | Normal | TruncatedNormal | Choice
"""Any of the distributions a study key can have."""

DISTRIBUTIONS: dict[str, type] = {"uniform": Uniform, "log_uniform": LogUniform,
                                  "normal": Normal, "truncated_normal": TruncatedNormal,
                                  "choice": Choice}
"""The distributions by their YAML name."""


def _named(name: Any, where: str) -> type:
    """The distribution class called ``name``, or a ValueError naming ``where``."""
    if name not in DISTRIBUTIONS:
        raise ValueError(f"{where}: {name!r} is not a distribution; expected one of "
                         f"{', '.join(DISTRIBUTIONS)}")
    return DISTRIBUTIONS[name]


def from_spec(mapping: Mapping[str, Any], where: str) -> Dist:
    """Build a distribution from its YAML form (see the module).

    Parameters
    ----------
    mapping : Mapping
        The short form (``{uniform: [0.5, 2]}``) or the long form
        (``{dist: normal, mean: 1, std: 0.1}``).
    where : str
        The mapping's path, that error messages start with (``vary.plant.J``).

    Returns
    -------
    Dist

    Raises
    ------
    ValueError
        One line naming the field's path (``vary.plant.J.high``), its value and what was
        expected.
    """
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{where}: {mapping!r} is not a mapping; expected "
                         "{uniform: [low, high]} or {dist: normal, mean: ..., std: ...}")
    if "dist" in mapping:
        cls = _named(mapping["dist"], f"{where}.dist")
        fields = {k: v for k, v in mapping.items() if k != "dist"}
        names = [f.name for f in dataclasses.fields(cls)]
        for key in fields:
            if key not in names:
                raise ValueError(f"{where}.{key}: {fields[key]!r} is not a field of "
                                 f"{mapping['dist']}; expected {', '.join(names)}")
        for f in dataclasses.fields(cls):
            if f.name not in fields and f.default is dataclasses.MISSING:
                raise ValueError(f"{where}.{f.name}: missing; expected a value "
                                 f"({mapping['dist']} takes {', '.join(names)})")
    elif len(mapping) == 1:
        ((name, args),) = mapping.items()
        cls = _named(name, where)
        names = [f.name for f in dataclasses.fields(cls)
                 if f.default is dataclasses.MISSING]
        if cls is Choice:
            fields = {"values": args}
        elif isinstance(args, (list, tuple)) and len(args) == len(names):
            fields = dict(zip(names, args))
        else:
            raise ValueError(f"{where}.{name}: {args!r} is not a list of {len(names)} "
                             f"numbers; expected [{', '.join(names)}]")
    else:
        raise ValueError(f"{where}: {dict(mapping)!r} has {len(mapping)} keys and no "
                         "'dist'; expected one key naming the distribution, or 'dist'")
    try:
        return cls(**fields)
    except ValueError as error:
        raise ValueError(f"{where}.{error}") from None
