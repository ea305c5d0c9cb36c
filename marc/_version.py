"""The version of marc (one place: the package, the CLI and the sweep journal read it)."""

__version__ = "0.5.0"
