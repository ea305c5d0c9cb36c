"""The model files shipped with marc (``models/`` in the source tree, ``marc/models/`` in a
wheel: MuJoCo Menagerie's layout)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["model_path"]


def model_path(name: str = "bench.xml") -> Path:
    """Path of a model file shipped with the package (``models/`` in the source tree).

    Parameters
    ----------
    name : str
        File name inside ``models/``.

    Returns
    -------
    Path
        Absolute path of the file.
    """
    installed = Path(str(resources.files("marc").joinpath("models", name)))
    if installed.exists():                      # wheel: models/ is packaged as marc/models/
        return installed
    return Path(__file__).resolve().parents[2] / "models" / name    # source tree
