"""The interface between a controller and :mod:`marc.scheduler`.

Within one tick of Tu the scheduler calls, in this fixed order (see the scheduler):

1. sample (the plant's encoder, every Ty),
2. :meth:`Controller.estimate` (every T_rls),
3. :meth:`Controller.frame` (every Tr, the feedforward frame),
4. :meth:`Controller.update` (every Tu: feedback on a fresh sample, plus the held feedforward),
5. hold and step (the plant).
"""

from __future__ import annotations

__all__ = ["Controller"]


class Controller:
    """Base class of the controllers the scheduler drives.

    Attributes
    ----------
    name : str
        Name from the scenario.
    u_ff : float
        Feedforward part of the last command [N m] (0 without feedforward).
    u_fb : float
        Feedback part of the last command [N m].
    uses_frame, uses_estimate : bool
        Whether :meth:`frame` / :meth:`estimate` do anything; the scheduler skips the calls
        when they do not.
    estimate_delay : int
        Ticks between the newest sample and the instant the estimator's regressor describes;
        the scheduler hands :meth:`estimate` the desired state of that instant.
    """

    uses_frame = False
    uses_estimate = False
    estimate_delay = 0

    def __init__(self, name: str) -> None:
        self.name = name
        self.u_ff = 0.0
        self.u_fb = 0.0

    def reset(self) -> None:
        """Return to the initial state before a run."""
        self.u_ff = 0.0
        self.u_fb = 0.0

    def estimate(self, theta_d: float, omega_d: float, alpha_d: float) -> None:
        """Estimator update, every T_rls (after the sample of that tick).

        Parameters
        ----------
        theta_d, omega_d, alpha_d : float
            Desired state ``estimate_delay`` ticks ago [rad], [rad/s], [rad/s^2].
        """

    def estimator_record(self) -> tuple:
        """After :meth:`estimate`: (J, D, U[, Fc], kappa, gate (18), updated), for the log."""
        raise NotImplementedError

    @property
    def estimates(self) -> dict[str, float] | None:
        """Final estimates {J, D, U} for the summary (None without an estimator)."""
        return None

    def frame(self, theta_d0: float, omega_d0: float, theta_d1: float, omega_d1: float) -> None:
        """Start a feedforward frame of Tr.

        Parameters
        ----------
        theta_d0, omega_d0 : float
            Desired state at this frame instant [rad], [rad/s].
        theta_d1, omega_d1 : float
            Desired state at the next frame instant [rad], [rad/s].
        """

    def update(self, j: int, y: float, theta_d: float, fresh: bool) -> float:
        """Torque command for this tick of Tu.

        Parameters
        ----------
        j : int
            Index of this tick within the current frame (0 at the frame instant).
        y : float
            Latest encoder sample [rad].
        theta_d : float
            Desired angle at this tick [rad].
        fresh : bool
            True when ``y`` was sampled at this tick (every Ty).

        Returns
        -------
        float
            Total torque command [N m]; the plant applies its torque limits.
        """
        raise NotImplementedError
