"""Checking what a controller hands the loop: its torque, its estimator records, its own
signals, and the exceptions its hooks raise (each becomes one
:class:`~marc.control.interface.ControllerError` line naming the time, the tick and the
hook)."""

from __future__ import annotations

import re

import numpy as np

from marc.control.interface import LOG_TIME, ControllerError, EstimatorRecord
from marc.sim.description import PlantError

__all__ = ["Divergence", "is_number", "fits", "short", "as_torque", "as_record", "signal_names",
           "signal_table", "one_line", "controller_failure", "MAX_SIGNALS"]

MAX_SIGNALS = 4096
"""Most signals a controller may log: 250 ticks of 4096 doubles are 8 MB a chunk, within
what the log's reader accepts (:data:`marc.results.mcap_file.MAX_CHUNK`)."""


class Divergence(RuntimeError):
    """A run went unstable; the message names the time, the signal and its value."""



def is_number(value: object) -> bool:
    """Whether ``value`` is a real number (an int, float or NumPy scalar or 0-d array, not
    a bool)."""
    if isinstance(value, np.ndarray):
        return value.shape == () and value.dtype.kind in "fiu"
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def fits(value: object) -> bool:
    """Whether a number converts to a float (a huge int does not).

    Parameters
    ----------
    value : object
        A number.

    Returns
    -------
    bool
    """
    try:
        float(value)
    except (OverflowError, TypeError, ValueError):
        return False
    return True


def short(value: object) -> str:
    """``value`` as a message names it: its repr cut to 40 characters, and its type.

    Parameters
    ----------
    value : object
        What a controller handed over.

    Returns
    -------
    str
    """
    try:
        text = repr(value)
    except Exception:                                # noqa: BLE001 - a user's broken __repr__
        text = "?"
    return f"{text if len(text) <= 40 else text[:37] + '...'} ({type(value).__name__})"


def as_torque(u: object, k: int, Tu: float) -> float:
    """A hook's return value as a float torque.

    Parameters
    ----------
    u : object
        What ``update`` returned.
    k : int
        The tick, for the message.
    Tu : float
        Control period [s], for the message.

    Returns
    -------
    float
        The torque [N m].

    Raises
    ------
    ControllerError
        If ``u`` is not a real number.
    """
    if is_number(u):
        try:
            return float(u)
        except (OverflowError, TypeError, ValueError):
            pass
    raise ControllerError(f"t = {k * Tu:.4f} s (tick {k}): update() returned {short(u)}, "
                          f"not a torque in N m")


def as_record(record: object, k: int, Tu: float) -> EstimatorRecord:
    """An ``estimate`` hook's return value checked field by field, or ControllerError."""
    if (type(record) is EstimatorRecord and type(record.J) is type(record.D) is type(record.U)
            is type(record.kappa) is float and (record.Fc is None or type(record.Fc) is float)
            and type(record.gate) is type(record.updated) is bool):
        return record                           # the usual case, checked cheaply
    where = f"t = {k * Tu:.4f} s (tick {k}): estimate() returned"
    if not isinstance(record, EstimatorRecord):
        raise ControllerError(f"{where} {short(record)}, not an EstimatorRecord or None")
    for name in ("J", "D", "U", "kappa", "Fc"):
        value = getattr(record, name)
        if not (is_number(value) and fits(value) or (name == "Fc" and value is None)):
            raise ControllerError(f"{where} a record whose {name} is {short(value)}, not a "
                                  f"number")
    for name in ("gate", "updated"):
        if not isinstance(getattr(record, name), (bool, np.bool_)):
            raise ControllerError(f"{where} a record whose {name} is "
                                  f"{short(getattr(record, name))}, not true or false")
    return record


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
"""A signal's name: a protobuf field name (the log's ``marc.Signals`` schema names them)."""


def signal_names(controller: object) -> tuple[str, ...]:
    """The controller's ``signals``, checked after ``reset``: names of number attributes."""
    names = getattr(controller, "signals", ()) or ()
    try:
        listed = tuple(names) if not isinstance(names, str) else None
    except TypeError:                                # not iterable
        listed = None
    if listed is None or not all(isinstance(n, str) for n in listed):
        raise ControllerError(f"t = 0.0000 s (tick 0): signals is {short(names)}, not a "
                              f"tuple of attribute names")
    names = listed
    if len(names) > MAX_SIGNALS:
        raise ControllerError(f"t = 0.0000 s (tick 0): signals names {len(names)} attributes, "
                              f"more than {MAX_SIGNALS} (the log's chunks are bounded)")
    for n in names:
        if not _NAME.fullmatch(n):
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, not a name "
                                  f"the log's schema can carry (ASCII letters, digits and _, "
                                  f"not starting with a digit)")
        if n == LOG_TIME:
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, the name the "
                                  f"log gives simulated time; rename that signal")
        if not hasattr(controller, n):
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, an attribute "
                                  f"the controller does not have after reset()")
        if not is_number(getattr(controller, n)):
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, which after "
                                  f"reset() is {short(getattr(controller, n))}, not a number")
    return tuple(names)


def signal_table(rows: list, names: tuple[str, ...], k0: int, Tu: float) -> np.ndarray:
    """The chunk's own signals as one array.

    Parameters
    ----------
    rows : list
        Per tick, the signals' values (a tuple, or the value of a single signal).
    names : tuple of str
        The signals' names.
    k0 : int
        The chunk's first tick, for the message.
    Tu : float
        Control period [s], for the message.

    Returns
    -------
    ndarray, shape (n, len(names))

    Raises
    ------
    ControllerError
        Naming the first value that is not a number, its tick and its signal.
    """
    if len(names) == 1:
        if set(map(type, rows)) <= {float}:                  # the usual case, at C speed
            return np.array(rows, dtype=float).reshape(len(rows), 1)
        rows = [(v,) for v in rows]
    for j, row in enumerate(rows):
        for name, value in zip(names, row):
            if type(value) is not float and not (is_number(value) and fits(value)):
                k = k0 + j
                error = ControllerError(f"t = {k * Tu:.4f} s (tick {k}): {name} is "
                                        f"{short(value)}, not a number")
                error.tick = k                  # the ticks before it are good: the log keeps them
                raise error
    return np.array(rows, dtype=float).reshape(len(rows), len(names))


def one_line(exc: BaseException) -> str:
    """``exc``'s message on one line, at most 200 characters (even if its __str__ fails)."""
    try:
        text = " ".join(str(exc).split())
    except Exception:                                # noqa: BLE001 - a user's broken __str__
        text = "(its message cannot be shown)"
    return text if len(text) <= 200 else text[:197] + "..."


def controller_failure(exc: BaseException, hooks: dict, marc_code: set, k: int,
                        Tu: float) -> ControllerError | None:
    """The :class:`ControllerError` of an exception the loop met in the controller's code.

    Parameters
    ----------
    exc : BaseException
        The exception.
    hooks : dict
        Hook name -> the controller's bound method (to name the one that raised).
    marc_code : set
        Code objects of marc's own calls in the loop (the plant's, the reference's): an
        exception raised there is marc's, not the controller's.
    k : int
        The tick.
    Tu : float
        Control period [s].

    Returns
    -------
    ControllerError or None
        One line naming the time, the tick, the hook and the cause; None for marc's own
        exceptions (and Ctrl-C), which must propagate.
    """
    if isinstance(exc, (KeyboardInterrupt, Divergence, ControllerError, PlantError)):
        return None
    tb = exc.__traceback__
    called = tb.tb_next if tb is not None else None
    code = called.tb_frame.f_code if called is not None else None
    if code in marc_code:
        return None
    where = next((f"{name}() raised " for name, hook in hooks.items()
                  if code is not None and getattr(hook, "__code__", None) is code), "")
    text = one_line(exc)
    return ControllerError(f"t = {k * Tu:.4f} s (tick {k}): {where}{type(exc).__name__}"
                           + (f": {text}" if text else ""))


