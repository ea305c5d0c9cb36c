"""Studies: uncertainty studies, calibration and error budgets over many runs."""
