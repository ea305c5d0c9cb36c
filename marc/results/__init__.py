"""Results stage: the typed run summary and the MCAP log (its format, writer and reader).

Publish-only; imports sim and the stages below it. :mod:`~marc.results.summary` holds the
records of ``summary.json``; :mod:`~marc.results.log_format` the log's channels, fields and
encoding; :mod:`~marc.results.log_writer` and :mod:`~marc.results.log_reader` write and read
it (on the container of :mod:`~marc.results.mcap_file`), :mod:`~marc.results.legacy` the
logs of older versions.
"""

from marc.results.log_reader import Batch, LogReader, read_log
from marc.results.log_writer import McapLog
from marc.results.mcap_file import RunFileError
from marc.results.summary import (ControllerSummary, FailedController, RunSummary, StudySummary,
                                  read_summary)

__all__ = ["McapLog", "LogReader", "Batch", "read_log", "read_summary", "RunFileError",
           "ControllerSummary", "FailedController", "RunSummary", "StudySummary"]
