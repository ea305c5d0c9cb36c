"""Keys marc knows can move nothing: why a swept or studied key may be inert.

The check is static, on a point's resolved scenario: it names the reason where the physics
makes a key inert (the coupling of a bench whose two sides are equal carries no torque; the
cogging's period count at zero amplitude), so
that a sweep or study can say why its axis measured nothing. A key it knows nothing about
gets "" here; :func:`marc.studies.statistics.inert_keys` finds inert keys from the results.
"""

from __future__ import annotations

from marc.config import Scenario

__all__ = ["inert_reason", "equal_sides", "sweep_inert_axes"]


def equal_sides(scenario: Scenario) -> bool:
    """Whether the bench's two sides are mirror images, so the coupling never twists.

    Parameters
    ----------
    scenario : Scenario
        A resolved scenario.

    Returns
    -------
    bool
        True for a bench with ``motor1_share`` 0.5, ``side1`` equal to ``side2`` (shares,
        friction, torque gain) and no external disturbance (which acts on one side).
    """
    plant = scenario.plant
    return (plant.kind == "bench" and plant.motor1_share == 0.5
            and plant.side1 == plant.side2 and not plant.disturbances)


def inert_reason(scenario: Scenario, key: str) -> str:
    """Why ``key`` cannot move any metric of ``scenario``, or "" if marc knows no reason.

    Parameters
    ----------
    scenario : Scenario
        A resolved scenario.
    key : str
        A dotted scenario key (``plant.coupling.stiffness``).

    Returns
    -------
    str
        One clause, such as "the coupling carries no torque: the sides are equal
        (motor1_share 0.5, side1 = side2)".
    """
    cogging = scenario.plant.actuator.cogging           # -amplitude sin(periods_per_rev theta)
    if key == "plant.actuator.cogging.periods_per_rev" and cogging.amplitude == 0.0:
        return "the cogging amplitude is 0 N m: there is no cogging torque"
    if not key.startswith("plant.coupling."):
        return ""
    if scenario.plant.kind == "ideal":
        return "the ideal plant is one rigid body: it has no coupling"
    if equal_sides(scenario):
        return ("the coupling carries no torque: the sides are equal (motor1_share 0.5, "
                "side1 = side2, no one-sided disturbance)")
    return ""


def sweep_inert_axes(sweep) -> dict[str, str]:
    """The axes of a sweep that marc knows are inert at every valid point, with why.

    Parameters
    ----------
    sweep : marc.sweep.Sweep
        A loaded sweep.

    Returns
    -------
    dict of str to str
        Axis key -> reason (:func:`inert_reason`), for the axes inert at every point.
    """
    scenarios = [p.scenario for p in sweep.points() if p.scenario is not None]
    found = {}
    for key in sweep.axis_names:
        reasons = {inert_reason(sc, key) for sc in scenarios}
        if scenarios and len(reasons) == 1 and "" not in reasons:
            found[key] = reasons.pop()
    return found
