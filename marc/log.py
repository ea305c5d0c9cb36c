"""The MCAP run log's reader under its first name: :func:`read_log`, :func:`read_summary`,
:class:`LogReader` and :class:`RunFileError` live in :mod:`marc.results`."""

from marc.results import LogReader, RunFileError, read_log, read_summary

__all__ = ["read_log", "read_summary", "LogReader", "RunFileError"]
