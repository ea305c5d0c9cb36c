"""A controller with a periodic excitation added to its command, for frequency responses
measured with the loop closed (control stage).

:class:`Injected` wraps any controller of :mod:`marc.control.interface`: the command it
returns is the controller's own, u_c, plus the excitation w[k] of the tick, so the drive
receives u = u_c + w (before the scheduler's torque limit). Both are logged as the
controller's ``signals`` (``excitation``, ``u_c``), from which the plant-input responses
follow (see :mod:`marc.studies.frf`). An adaptive controller's estimator is not called: its
estimate stays frozen at the value of :meth:`MarcController.hold_model
<marc.control.two_dof.MarcController.hold_model>` (or at its initial estimate).
"""

from __future__ import annotations

import numpy as np

from marc.control.interface import Context, Controller, Model, Observation

__all__ = ["Injected"]


class Injected:
    """``controller`` with ``excitation[k mod n]`` added to its command at tick k.

    Parameters
    ----------
    controller : Controller
        The controller in the loop; its ``frame`` hook is kept, its ``estimate`` hook is
        not (an adaptive estimate is frozen).
    excitation : array_like, shape (n,)
        One period of the excitation at the plant input [N m], sample k at t = k Tu.
    frozen : Model, optional
        The model an adaptive controller's feedforward holds during the measurement
        (through its ``hold_model(J, D, U)``; a controller without it is unaffected);
        None: its initial estimate.

    Attributes
    ----------
    signals : tuple of str
        ``("excitation", "u_c")``: logged after every update.
    excitation : float
        The excitation w added at the last tick [N m].
    u_c : float
        The controller's own command at the last tick [N m].
    """

    signals = ("excitation", "u_c")

    def __init__(self, controller: Controller, excitation: np.ndarray,
                 frozen: Model | None = None) -> None:
        w = np.asarray(excitation, dtype=float)
        if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)):
            raise ValueError("excitation: must be a non-empty 1-D array of finite torques [N m]")
        self.inner = controller
        self._w = w.tolist()
        self._n = w.size
        self.frozen = frozen
        frame = getattr(controller, "frame", None)
        if frame is not None:
            self.frame = frame
        self.excitation = self.u_c = 0.0

    def reset(self, context: Context) -> None:
        """Reset the controller, then hold its model if ``frozen`` is given.

        Parameters
        ----------
        context : Context
            Periods, nominal model, torque limit and seed of the run.
        """
        self.inner.reset(context)
        hold = getattr(self.inner, "hold_model", None)
        if self.frozen is not None and callable(hold):
            hold(self.frozen.J, self.frozen.D, self.frozen.U)
        self.excitation = self.u_c = 0.0

    def update(self, obs: Observation) -> float:
        """The controller's command plus this tick's excitation.

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.

        Returns
        -------
        float
            u_c + w[k mod n] [N m].
        """
        self.u_c = float(self.inner.update(obs))
        self.excitation = self._w[obs.k % self._n]
        return self.u_c + self.excitation
