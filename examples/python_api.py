"""marc from Python: load a scenario, override a key, run it, and use the numbers.

    python examples/python_api.py            (from the repository's root)

It runs examples/disturbance_observer.yaml for one period (2 s) on the bench and on the
ideal model, and prints each controller's RMSD and its worst error after a direction change.
"""

from pathlib import Path

import numpy as np

import marc

HERE = Path(__file__).resolve().parent

scenario = marc.load_scenario(HERE / "disturbance_observer.yaml", overrides={"duration": 2.0})
for plant in ("bench", "ideal"):
    result = marc.run(scenario, plant=plant)
    for name, c in result.controllers.items():
        after = (c.t >= 1.0) & (c.t < 1.25)             # the window after the reversal at 1 s
        peak = np.max(np.abs(c.theta_d - c.theta1)[after])
        print(f"{plant:5s} {name:4s} RMSD {c.rmsd:.3e} rad, peak after the reversal "
              f"{peak:.3e} rad ({c.reversal_peaks[0]:.3e} in summary.json), "
              f"{len(c.t)} ticks")
