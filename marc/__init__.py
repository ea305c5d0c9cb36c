"""marc: a MuJoCo virtual test bench for multirate adaptive robust control (MARC) of the
tilting table of a five-axis machine tool.

Data flow: scenario (:mod:`marc.scenario`) -> plant (:mod:`marc.plant`) and controller
(:mod:`marc.control`) -> multirate loop (:mod:`marc.scheduler`) -> log (:mod:`marc.log`)
-> metrics (:mod:`marc.metrics`). :func:`marc.runner.run` ties them together; the ``marc``
command (:mod:`marc.cli`) calls it.
"""

__version__ = "0.2.0"
