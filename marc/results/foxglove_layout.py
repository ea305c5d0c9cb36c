"""A Foxglove layout written beside each run's log: every controller's tracking error and
torque command against simulated time, in one import.

Each message of ``/<name>/ticks`` holds a chunk of ticks as arrays (:mod:`marc.results.
log_format`), so a Plot panel on the message time would put a chunk's 250 values at one
instant. The layout's Plot panels are XY plots instead (Foxglove's X-axis value type
**Expression**, ``xAxisVal: "custom"`` in the layout file): y is ``/<name>/ticks.error[:]``
or ``.u[:]``, x is the same message's ``t_ns[:]``, the simulated time of each tick [ns].
No field is added to the log for it (a time in seconds would add 8 bytes a tick before
compression); the x axis is in nanoseconds.

The file is JSON as Foxglove's *Import from file...* of the layouts menu reads it:
``configById`` (a Plot panel per controller and quantity), ``layout`` (the panels'
mosaic: a column per controller, error over command) and the global settings.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

__all__ = ["layout", "write_layout", "LAYOUT_FILE", "message_paths"]

LAYOUT_FILE = "foxglove_layout.json"
"""The layout's file name, beside ``run.mcap``."""

_SERIES = (("error", "tracking error theta_d - theta1 [rad]"),
           ("u", "torque command u [N m]"))
"""(field of ``ticks``, the panel's title after the controller's name)."""


def _panel_id(i: int) -> str:
    return f"Plot!marc{i}"


def _plot(name: str, field: str, what: str) -> dict[str, Any]:
    topic = f"/{name}/ticks"
    return {"title": f"{name}: {what} against t [ns]",
            "paths": [{"value": f"{topic}.{field}[:]", "enabled": True,
                       "label": f"{name} {field}", "timestampMethod": "receiveTime",
                       "showLine": True}],
            "xAxisVal": "custom",
            "xAxisPath": {"value": f"{topic}.t_ns[:]", "enabled": True},
            "showLegend": True, "legendDisplay": "floating", "showXAxisLabels": True,
            "showYAxisLabels": True, "isSynced": False, "showPlotValuesInLegend": False}


def _mosaic(items: list[Any], direction: str) -> Any:
    """A binary mosaic tree of ``items`` split evenly along ``direction``."""
    if len(items) == 1:
        return items[0]
    half = len(items) // 2
    return {"first": _mosaic(items[:half], direction),
            "second": _mosaic(items[half:], direction),
            "direction": direction, "splitPercentage": 100.0 * half / len(items)}


def layout(controllers: Sequence[str]) -> dict[str, Any]:
    """The layout of a run with these controllers.

    Parameters
    ----------
    controllers : sequence of str
        Controller names, in the run's order.

    Returns
    -------
    dict
        The layout's JSON object.
    """
    config: dict[str, Any] = {}
    columns = []
    for name in controllers:
        ids = []
        for field, what in _SERIES:
            ids.append(_panel_id(len(config)))
            config[ids[-1]] = _plot(name, field, what)
        columns.append(_mosaic(ids, "column"))
    return {"configById": config, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0},
            "layout": _mosaic(columns, "row") if columns else None}


def message_paths(data: dict[str, Any]) -> list[str]:
    """Every message path of a layout (the y and x paths of its Plot panels).

    Parameters
    ----------
    data : dict
        A layout's JSON object.

    Returns
    -------
    list of str
    """
    out = []
    for panel in data["configById"].values():
        out += [p["value"] for p in panel.get("paths", [])]
        if "xAxisPath" in panel:
            out.append(panel["xAxisPath"]["value"])
    return out


def write_layout(folder: str | Path, controllers: Sequence[str]) -> Path:
    """Write :data:`LAYOUT_FILE` for a run's controllers into its folder.

    Parameters
    ----------
    folder : str or Path
        The run folder (beside ``run.mcap``).
    controllers : sequence of str
        Controller names.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(folder) / LAYOUT_FILE
    path.write_text(json.dumps(layout(controllers), indent=1) + "\n")
    return path
