"""Figures of runs, studies, sweeps and comparisons (PNG and SVG), in one style.

* :mod:`marc.plots.run`: the figures of one run, the analogues of the paper's Figs. 6, 9,
  10 and 11 (``trajectory``, ``errors``, ``errors_adaptive``, ``estimates``, ``pe``);
* :mod:`marc.plots.study`: ``study`` (a scenario's variants), ``sweep`` (``marc sweep``)
  and ``compare`` (``marc compare``);
* :mod:`marc.plots.style`: what they share: a fixed style per controller, sizes for print
  at one column, units from the scenario schema, PNG and SVG files.

``marc plot RUN_DIR`` and ``marc run --plot`` call :func:`plot_run`. Each figure is built
as a :class:`matplotlib.figure.Figure` (:func:`run_figures`, :func:`study_figure`,
:func:`sweep_figure`, :func:`compare_figure`) and saved directly, without pyplot:
importing or using this package selects no backend, opens no window and leaves the
program's own matplotlib backend alone.
"""

from marc.plots.run import plot_run, run_figures
from marc.plots.series import RunSeries, read_series
from marc.plots.study import (compare_figure, plot_compare, plot_study, plot_sweep, study_figure,
                              sweep_figure)
from marc.plots.style import BUCKETS, controller_styles, schema_unit

__all__ = ["plot_run", "read_series", "run_figures", "RunSeries", "plot_compare",
           "compare_figure", "plot_study", "study_figure", "plot_sweep", "sweep_figure",
           "controller_styles", "schema_unit", "BUCKETS"]
